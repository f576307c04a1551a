"""Procedural generators, one module per family of classes. Importing this package registers them all.

basic (book, can, bowl, plate, mug, file_box); kitchen families: containers, food, cookware, cutlery,
appliances (shared helpers in _kitchen_helpers); devices: computing, audio, handheld, home_devices
(_device_helpers); other objects: apparel, stationery, toys, decor, personal (_misc_helpers).
"""

from scene_gen.assets.generators import (  # noqa: F401
    apparel,
    appliances,
    audio,
    basic,
    computing,
    containers,
    cookware,
    cutlery,
    decor,
    food,
    handheld,
    home_devices,
    personal,
    stationery,
    toys,
)
