"""Plausible materials and base colours per tabletop class (instead of random saturated colours).

A material family (`MATERIALS`) fixes the reflectance (toolkit.contracts.Material: roughness, specular,
metallic); a class palette (`PALETTES`) lists, for the class's parts, which families and base colours
real objects of that class have. Parts are ranked by surface area: part 0 (the body) draws from the
palette's first slot, part 1 from the second, and so on (the last slot serves every further part).
A slot's colours are RGB uint8 triples; a drawn colour is jittered by a few levels so no two
instances match exactly.

A generator that paints its parts keeps its colours for them (they were chosen per part: a black
screen, a steel blade); the palette then only supplies the material. One-colour meshes (book, can,
bowl, plate, mug, file box, and imported meshes without colours) get their colour from the palette.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from toolkit.contracts import Material

#: Material families (glTF-like roughness; specular strength; metallic).
MATERIALS: dict[str, Material] = {
    m.name: m
    for m in (
        Material("ceramic", roughness=0.25, specular=0.5, metallic=0.0),
        Material("glass", roughness=0.05, specular=0.9, metallic=0.0),
        Material("wood", roughness=0.7, specular=0.15, metallic=0.0),
        Material("metal", roughness=0.3, specular=0.8, metallic=1.0),
        Material("brushed_metal", roughness=0.5, specular=0.6, metallic=1.0),
        Material("plastic_matte", roughness=0.75, specular=0.2, metallic=0.0),
        Material("plastic_glossy", roughness=0.3, specular=0.5, metallic=0.0),
        Material("paper", roughness=0.9, specular=0.05, metallic=0.0),
        Material("cardboard", roughness=0.95, specular=0.03, metallic=0.0),
        Material("fabric", roughness=1.0, specular=0.02, metallic=0.0),
        Material("leather", roughness=0.6, specular=0.25, metallic=0.0),
        Material("rubber", roughness=0.9, specular=0.1, metallic=0.0),
        Material("fruit_skin", roughness=0.45, specular=0.35, metallic=0.0),
        Material("vegetable", roughness=0.6, specular=0.2, metallic=0.0),
        Material("wax", roughness=0.5, specular=0.2, metallic=0.0),
        Material("food", roughness=0.85, specular=0.08, metallic=0.0),
        Material("leaf", roughness=0.6, specular=0.2, metallic=0.0),
        Material("screen", roughness=0.08, specular=0.85, metallic=0.0),
        Material("painted", roughness=0.55, specular=0.3, metallic=0.0),
    )
}

WHITE = (236, 234, 228)
OFF_WHITE = (222, 216, 200)
CREAM = (238, 228, 200)
BLACK = (30, 30, 32)
GREY = (128, 130, 134)
STEEL = (190, 192, 198)
CHROME = (210, 212, 216)
PASTELS = ((170, 200, 220), (220, 190, 190), (200, 220, 190), (225, 215, 170), (200, 190, 220))
EARTH = ((150, 90, 60), (120, 70, 45), (90, 60, 40), (170, 120, 80))
GLASS = ((200, 225, 215), (60, 110, 60), (110, 70, 30), (215, 225, 230), (40, 80, 40))
WOODS = ((196, 154, 108), (160, 110, 70), (120, 80, 50), (214, 180, 136), (140, 96, 62))
PRINTS = ((180, 40, 40), (40, 70, 150), (30, 120, 70), (220, 160, 30), (120, 40, 120), (220, 220, 215), (30, 30, 35))
DEVICE = (BLACK, (55, 57, 62), GREY, STEEL, WHITE)
FABRICS = ((150, 40, 40), (40, 60, 120), (35, 35, 38), (120, 90, 60), (200, 180, 150), (70, 110, 70), (110, 110, 115))


@dataclass(frozen=True)
class Slot:
    """One part's options: material family names and base colours (RGB uint8), drawn uniformly."""

    materials: tuple[str, ...]
    colors: tuple[tuple[int, int, int], ...]


def _s(materials, colors) -> Slot:
    materials = (materials,) if isinstance(materials, str) else tuple(materials)
    return Slot(materials, tuple(tuple(int(x) for x in c) for c in colors))


#: Per class: slots for its parts, by decreasing surface area (the last slot serves the rest).
PALETTES: dict[str, tuple[Slot, ...]] = {
    "bag": (_s(("fabric", "leather"), FABRICS + EARTH), _s("metal", (STEEL,))),
    "bottle": (_s(("glass", "plastic_glossy"), GLASS), _s(("plastic_glossy", "metal"), (WHITE, BLACK, (180, 40, 40), (40, 70, 150), STEEL))),
    "bowl": (_s("ceramic", (WHITE, CREAM) + PASTELS + EARTH[:2]),),
    "camera": (_s(("plastic_matte", "brushed_metal"), DEVICE[:3]), _s("glass", (BLACK,)), _s("plastic_matte", DEVICE)),
    "can": (_s("metal", PRINTS + (STEEL,)), _s("metal", (STEEL, CHROME))),
    "cap": (_s("fabric", FABRICS), _s("fabric", FABRICS)),
    "clock": (_s(("plastic_glossy", "wood", "metal"), DEVICE + WOODS[:2]), _s("paper", (WHITE, CREAM)), _s("metal", (BLACK, STEEL))),
    "keyboard": (_s("plastic_matte", (BLACK, (55, 57, 62), WHITE, GREY)), _s("plastic_matte", (BLACK, WHITE, GREY))),
    "display": (_s("plastic_matte", (BLACK, (55, 57, 62), STEEL)), _s("screen", (BLACK,)), _s("plastic_matte", DEVICE)),
    "earphone": (_s(("plastic_glossy", "plastic_matte"), DEVICE), _s("rubber", (BLACK, GREY))),
    "jar": (_s("glass", GLASS[:1] + GLASS[3:4]), _s(("metal", "plastic_glossy"), (STEEL, (180, 40, 40), WHITE, (220, 160, 30)))),
    "knife": (_s("metal", (STEEL, CHROME)), _s(("plastic_matte", "wood"), (BLACK,) + WOODS[:3])),
    "lamp": (_s(("metal", "plastic_glossy", "painted"), DEVICE + ((180, 40, 40), (40, 70, 150))), _s(("fabric", "plastic_matte"), (WHITE, CREAM, BLACK))),
    "laptop": (_s("brushed_metal", (STEEL, GREY, (55, 57, 62))), _s("screen", (BLACK,)), _s("plastic_matte", (BLACK, GREY))),
    "microphone": (_s("metal", (BLACK, STEEL, GREY)), _s("rubber", (BLACK,))),
    "microwave": (_s(("painted", "brushed_metal"), (WHITE, BLACK, STEEL, GREY)), _s("glass", (BLACK,)), _s("plastic_matte", DEVICE)),
    "mug": (_s("ceramic", (WHITE, CREAM, BLACK) + PASTELS + PRINTS[:4]),),
    "printer": (_s("plastic_matte", (WHITE, BLACK, GREY, OFF_WHITE)), _s("plastic_matte", DEVICE)),
    "remote_control": (_s("plastic_matte", (BLACK, (55, 57, 62), GREY, WHITE)), _s("rubber", (GREY, BLACK, (180, 40, 40)))),
    "phone": (_s(("plastic_glossy", "brushed_metal"), DEVICE), _s("screen", (BLACK,)), _s("plastic_matte", DEVICE)),
    "alarm": (_s(("plastic_glossy", "metal", "painted"), DEVICE + ((180, 40, 40), (40, 70, 150))), _s("paper", (WHITE, CREAM)), _s("metal", (STEEL,))),
    "book": (_s("paper", PRINTS + EARTH),),
    "cake": (_s("food", ((240, 225, 200), (110, 60, 40), (240, 200, 210), (250, 245, 235))), _s("food", ((200, 40, 60), (250, 245, 235), (110, 60, 40)))),
    "calculator": (_s("plastic_matte", (BLACK, (55, 57, 62), GREY)), _s("screen", ((150, 165, 140),)), _s("rubber", DEVICE)),
    "candle": (_s("wax", (CREAM, WHITE, (200, 60, 60), (240, 220, 160))), _s(("glass", "metal"), (STEEL, (215, 225, 230)))),
    "charger": (_s("plastic_glossy", (WHITE, BLACK, GREY)), _s("metal", (STEEL,))),
    "chessboard": (_s(("wood", "plastic_matte"), WOODS), _s(("wood", "plastic_glossy"), (WHITE, BLACK, WOODS[2]))),
    "coffee_machine": (_s(("plastic_glossy", "brushed_metal"), DEVICE), _s(("metal", "plastic_matte"), (STEEL, BLACK))),
    "comb": (_s(("plastic_glossy", "wood"), (BLACK, (120, 70, 45)) + WOODS[:2] + ((180, 40, 40),)),),
    "cutting_board": (_s("wood", WOODS), _s(("wood", "metal"), WOODS + (STEEL,))),
    "dishes": (_s("ceramic", (WHITE, CREAM) + PASTELS[:3]), _s("ceramic", (WHITE,) + PASTELS)),
    "doll": (_s("fabric", FABRICS), _s("plastic_matte", ((240, 200, 170), (210, 160, 120), (150, 100, 70))), _s("fabric", FABRICS)),
    "eraser": (_s("rubber", (WHITE, (230, 150, 160), (150, 180, 220))), _s("cardboard", PRINTS[:3])),
    "eye_glasses": (_s(("plastic_glossy", "metal"), (BLACK, (120, 70, 45), STEEL, (160, 120, 60))), _s("glass", ((210, 220, 225),))),
    "file_box": (_s(("cardboard", "plastic_matte"), ((200, 170, 120), (180, 150, 105)) + PRINTS[:5]),),
    "fork": (_s("metal", (STEEL, CHROME)), _s(("plastic_matte", "wood"), (BLACK,) + WOODS[:2])),
    "fruit": (_s("fruit_skin", ((200, 30, 30), (240, 200, 40), (120, 180, 50), (240, 140, 30), (90, 30, 60))), _s("leaf", ((90, 70, 40), (60, 130, 50)))),
    "globe": (_s("plastic_glossy", ((50, 100, 170), (70, 130, 190))), _s(("metal", "wood"), (STEEL, (160, 120, 60)) + WOODS[:2])),
    "hat": (_s(("fabric", "leather"), FABRICS + EARTH), _s("fabric", FABRICS)),
    "mirror": (_s("glass", ((215, 222, 228),)), _s(("metal", "wood", "plastic_glossy"), (STEEL, (160, 120, 60), BLACK) + WOODS[:2])),
    "notebook": (_s(("paper", "cardboard", "leather"), PRINTS + EARTH), _s("paper", (WHITE, OFF_WHITE)), _s("metal", (STEEL,))),
    "pencil": (_s("painted", ((230, 180, 30), (40, 90, 60), (180, 40, 40), BLACK)), _s("wood", WOODS[3:4]), _s("rubber", ((230, 150, 160),))),
    "plant": (_s(("ceramic", "plastic_matte"), EARTH + (WHITE, (170, 90, 60))), _s("leaf", ((60, 130, 50), (40, 100, 40), (90, 150, 60))), _s("food", ((90, 60, 40),))),
    "plate": (_s("ceramic", (WHITE, CREAM, OFF_WHITE) + PASTELS[:2]),),
    "radio": (_s(("plastic_matte", "wood"), DEVICE + WOODS[:2]), _s("metal", (STEEL, BLACK)), _s("plastic_matte", DEVICE)),
    "ruler": (_s(("plastic_glossy", "wood", "metal"), ((225, 228, 230), WOODS[3], STEEL)),),
    "saucepan": (_s(("metal", "brushed_metal"), (STEEL, CHROME, (40, 40, 42))), _s(("plastic_matte", "wood"), (BLACK,) + WOODS[:2])),
    "spoon": (_s("metal", (STEEL, CHROME)), _s(("plastic_matte", "wood"), (BLACK,) + WOODS[:2])),
    "tea_pot": (_s("ceramic", (WHITE, CREAM) + PASTELS + EARTH[:2]), _s("ceramic", (WHITE,) + EARTH[:2])),
    "toaster": (_s(("brushed_metal", "painted"), (STEEL, WHITE, BLACK, (180, 40, 40))), _s("plastic_matte", (BLACK, GREY))),
    "vase": (_s(("ceramic", "glass"), (WHITE, (50, 80, 140)) + PASTELS + EARTH + GLASS[:1]),),
    "vegetables": (_s("vegetable", ((230, 120, 30), (60, 130, 50), (200, 40, 40), (230, 220, 170), (110, 60, 110))), _s("leaf", ((60, 130, 50),))),
}
DEFAULT_PALETTE: tuple[Slot, ...] = (_s(("plastic_matte", "plastic_glossy", "painted"), DEVICE + PRINTS),)


def palette(class_name: str) -> tuple[Slot, ...]:
    """The class's slots (DEFAULT_PALETTE for classes without their own, e.g. distractors)."""
    return PALETTES.get(class_name, DEFAULT_PALETTE)


def slot(class_name: str, rank: int) -> Slot:
    """The slot of the part of surface-area rank `rank` (0 = largest)."""
    slots = palette(class_name)
    return slots[min(rank, len(slots) - 1)]


def draw_material(rng: np.random.Generator, class_name: str, rank: int = 0) -> Material:
    """A material for part `rank` of a `class_name` object."""
    options = slot(class_name, rank).materials
    return MATERIALS[options[int(rng.integers(len(options)))]]


def draw_color(rng: np.random.Generator, class_name: str, rank: int = 0, jitter: int = 10) -> np.ndarray:
    """(3,) uint8 base colour for part `rank` of a `class_name` object (a palette colour, jittered)."""
    options = slot(class_name, rank).colors
    base = np.asarray(options[int(rng.integers(len(options)))], dtype=np.int64)
    return np.clip(base + rng.integers(-jitter, jitter + 1, 3), 0, 255).astype(np.uint8)
