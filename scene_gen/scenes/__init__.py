"""Scene composition: tables, background, object placement."""
