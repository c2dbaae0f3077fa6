"""Fixtures of the rendering tests: a small box mesh and a reader for written images."""
import numpy as np
import pytest
from PIL import Image

from softsim.mesh import box_mesh


@pytest.fixture
def slab():
    """A 40 x 10 x 5 mm slab of 8 x 2 x 1 cells (96 tets), in metres."""
    return box_mesh((0.0, 0.0, 0.0), (0.040, 0.010, 0.005), (8, 2, 1))


def _read_frames(path):
    """All frames of an image file as RGB uint8 arrays (one for a PNG, T for a GIF)."""
    with Image.open(path) as im:
        frames = []
        for i in range(getattr(im, "n_frames", 1)):
            im.seek(i)
            frames.append(np.asarray(im.convert("RGB")))
    return frames


def _saturated(rgb, threshold=60):
    """Mask of strongly coloured pixels (the colour-mapped body and colour bar, not text or grid)."""
    rgb = rgb.astype(int)
    return rgb.max(axis=2) - rgb.min(axis=2) > threshold


def _assert_not_blank(rgb):
    assert len(np.unique(rgb.reshape(-1, 3), axis=0)) > 10, "the image is (nearly) a single colour"


@pytest.fixture
def read_frames():
    """``read_frames(path)``: all frames of an image file as RGB uint8 arrays."""
    return _read_frames


@pytest.fixture
def saturated():
    """``saturated(rgb)``: mask of strongly coloured pixels (colour-mapped body, colour bar)."""
    return _saturated


@pytest.fixture
def assert_not_blank():
    """``assert_not_blank(rgb)``: fail if the image is (nearly) one colour."""
    return _assert_not_blank
