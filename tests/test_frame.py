"""Linear gray from display RGB: the sRGB transfer function and Rec. 709 weights, by known values."""

import numpy as np

from etsim.render.frame import linear_gray


def test_known_codes():
    rgb = np.array(
        [[[0, 0, 0], [255, 255, 255], [128, 128, 128], [255, 0, 0], [0, 255, 0], [0, 0, 255]]], np.uint8
    )
    gray = linear_gray(rgb)[0]
    mid = ((128 / 255 + 0.055) / 1.055) ** 2.4  # 0.21586, IEC 61966-2-1
    np.testing.assert_allclose(gray, [0.0, 1.0, mid, 0.2126, 0.7152, 0.0722], atol=1e-6)
    assert gray.dtype == np.float32


def test_dark_codes_are_linear_segment():
    rgb = np.full((1, 1, 3), 10, np.uint8)
    np.testing.assert_allclose(linear_gray(rgb)[0, 0], 10 / 255 / 12.92, rtol=1e-5)
