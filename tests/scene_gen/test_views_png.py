"""scene_gen.views.png: PNGs that PIL (an independent decoder) reads back to the same pixels, dtype and mode."""

from __future__ import annotations

import io

import numpy as np
import pytest
from PIL import Image

from scene_gen.views.png import encode_png


@pytest.mark.parametrize("shape,dtype,mode", [((7, 5), np.uint8, "L"), ((6, 9), np.uint16, "I;16"),
                                              ((4, 3, 3), np.uint8, "RGB"), ((3, 8, 4), np.uint8, "RGBA")])
def test_round_trip_through_pil(shape, dtype, mode):
    a = np.random.default_rng(0).integers(0, np.iinfo(dtype).max, size=shape, endpoint=True).astype(dtype)
    im = Image.open(io.BytesIO(encode_png(a)))
    assert im.mode == mode and im.size == (shape[1], shape[0])
    back = np.asarray(im)
    assert back.dtype == dtype and np.array_equal(back, a)


def test_bool_is_0_and_255_and_bad_input_is_refused():
    m = np.zeros((4, 4), bool)
    m[1:3, 2] = True
    assert np.array_equal(np.asarray(Image.open(io.BytesIO(encode_png(m)))), m.astype(np.uint8) * 255)
    for bad in (np.zeros((3, 3), np.int32), np.zeros((3, 3, 2), np.uint8), np.zeros((0, 4), np.uint8),
                np.zeros((3, 3, 3), np.uint16)):
        with pytest.raises(ValueError, match="encode_png"):
            encode_png(bad)
