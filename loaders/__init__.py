"""Dataset formats and converters (TO-Scene, ...). Imports no torch outside `loaders.torch`."""
