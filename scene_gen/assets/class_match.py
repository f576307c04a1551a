"""Which TO-Scene class an object name means: one matcher for YCB names, folder names and manifests.

Real mesh libraries name objects "003_cracker_box", "065-a_cups", "Remote Control", "mugs". The
matcher strips an id prefix, then tries, in order (the first rule that answers wins, and its name
is reported):

    map         the user's name map (name -> class, "otherprop"/"distractor", or "skip")
    distractor  the names "otherprop" / "distractor"
    exact       a TO-Scene class name (loosely: "Remote Control" = "remote_control")
    synonym     a built-in synonym ("cup" -> mug, "marker" -> pencil, "monitor" -> display, fruit names)
    plural      the singular of a class or synonym ("plates" -> plate)
    head        the last word names a class or synonym ("tomato_soup_can" -> can, "skillet_lid" -> none)
    fuzzy       a class name within difflib ratio 0.85 ("keybord" -> keyboard)

A name no rule matches gives None (the caller makes it a distractor or skips it).
"""

from __future__ import annotations

import difflib
import re
from dataclasses import dataclass

from toolkit.taxonomy import normalise_name, tabletop_classes

#: Class name of distractors: objects of no tabletop class, labelled NYU40 40 "otherprop".
DISTRACTOR_NAME = "otherprop"

#: Built-in synonyms (normalised name -> TO-Scene class name).
SYNONYMS: dict[str, str] = {
    "cup": "mug", "cups": "mug", "teacup": "mug", "coffee_mug": "mug", "tumbler": "mug",
    "marker": "pencil", "pen": "pencil", "crayon": "pencil", "highlighter": "pencil",
    "monitor": "display", "screen": "display", "tv": "display", "television": "display",
    "cellphone": "phone", "cell_phone": "phone", "smartphone": "phone", "mobile_phone": "phone", "telephone": "phone",
    "glasses": "eye_glasses", "eyeglasses": "eye_glasses", "spectacles": "eye_glasses", "sunglasses": "eye_glasses",
    "headphone": "earphone", "headphones": "earphone", "earbuds": "earphone", "headset": "earphone",
    "teapot": "tea_pot", "kettle": "tea_pot", "pot": "saucepan", "pan": "saucepan", "frying_pan": "saucepan",
    "flower_pot": "plant", "flowerpot": "plant", "potted_plant": "plant", "houseplant": "plant",
    "remote": "remote_control", "controller": "remote_control",
    "alarm_clock": "alarm", "watch": "clock", "backpack": "bag", "handbag": "bag", "purse": "bag",
    "coffee_maker": "coffee_machine", "espresso_machine": "coffee_machine", "notepad": "notebook",
    "binder": "file_box", "magazine_file": "file_box", "tin": "can", "soda_can": "can", "dish": "dishes",
    "chopping_board": "cutting_board", "cap_hat": "cap", "baseball_cap": "cap", "bleach_cleanser": "bottle",
    "pitcher": "tea_pot", "jug": "jar", "doll_figure": "doll", "figurine": "doll", "teddy_bear": "doll",
    # fruit and vegetables are one class each in TO-Scene
    **{f: "fruit" for f in ("apple", "banana", "orange", "lemon", "lime", "peach", "pear", "plum", "strawberry",
                            "grape", "grapes", "kiwi", "mango", "apricot", "cherry", "melon", "avocado")},
    **{v: "vegetables" for v in ("carrot", "tomato", "potato", "onion", "cucumber", "pepper", "bell_pepper",
                                 "eggplant", "broccoli", "cabbage", "lettuce", "corn", "garlic", "zucchini")},
}
_FUZZY_CUTOFF = 0.85
#: "003_", "065-a_", "072-e_" and the like in front of a name.
_ID_PREFIX = re.compile(r"^\d+(?:-[a-z])?_")


@dataclass(frozen=True)
class ClassMatch:
    """Attributes: name: the input name.  cls: TO-Scene class name, DISTRACTOR_NAME, or None (no match;
    or "skip" asked for by a name map).  rule: which rule decided (see the module docstring)."""

    name: str
    cls: str | None
    rule: str

    def describe(self) -> str:
        target = self.cls if self.cls is not None else "no class"
        return f"{self.name} -> {target} ({self.rule})"


def _class_names() -> frozenset[str]:
    return frozenset(c.name for c in tabletop_classes())


def _lookup(word: str) -> str | None:
    if word in _class_names():
        return word
    return SYNONYMS.get(word)


def strip_id_prefix(name: str) -> str:
    """"003_cracker_box" -> "cracker_box" (normalised); names without a numeric prefix are kept."""
    return _ID_PREFIX.sub("", normalise_name(name))


def match_class(name: str, name_map: dict[str, str | None] | None = None) -> ClassMatch:
    """The TO-Scene class `name` means (see the module docstring for the rules)."""
    key = normalise_name(name)
    bare = strip_id_prefix(name)
    for k in (key, bare):
        if name_map and k in name_map:
            return ClassMatch(name, name_map[k], "map")
    if bare in (DISTRACTOR_NAME, "distractor"):
        return ClassMatch(name, DISTRACTOR_NAME, "distractor")
    if bare in _class_names():
        return ClassMatch(name, bare, "exact")
    if bare in SYNONYMS:
        return ClassMatch(name, SYNONYMS[bare], "synonym")
    for singular in (bare[:-1] if bare.endswith("s") else None, bare[:-2] if bare.endswith("es") else None):
        if singular and _lookup(singular):
            return ClassMatch(name, _lookup(singular), "plural")
    words = bare.split("_")
    if len(words) > 1:
        head = words[-1]
        found = _lookup(head) or (_lookup(head[:-1]) if head.endswith("s") else None)
        if found:
            return ClassMatch(name, found, "head")
    close = difflib.get_close_matches(bare, sorted(_class_names()), n=1, cutoff=_FUZZY_CUTOFF)
    if close:
        return ClassMatch(name, close[0], "fuzzy")
    return ClassMatch(name, None, "none")
