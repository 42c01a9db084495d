"""parvo.dask: chunked pyramids equal the in-memory texture's levels bit for bit."""

from __future__ import annotations

import pickle

import numpy as np
import pytest

import parvo
from parvo import Texture

da = pytest.importorskip("dask.array")
import parvo.dask as pd  # noqa: E402


def _image(shape, dtype, seed):
    rng = np.random.default_rng(seed)
    if np.dtype(dtype).kind == "u":
        return rng.integers(0, np.iinfo(dtype).max + 1, size=shape, dtype=dtype)
    return rng.random(shape).astype(dtype)


def _linear(level, srgb):
    """A stored level decoded as the texture decodes it (the decode is one-to-one on codes)."""
    if level.dtype == np.float32:
        return np.asarray(level, np.float32).reshape(level.shape[0], level.shape[1], -1)
    return Texture(level, srgb, mipmaps=False).level(0).reshape(level.shape[0], level.shape[1], -1)


CASES = [
    # shape, dtype, srgb
    ((37, 50, 3), np.uint8, None),  # sRGB RGB, odd sizes: polyphase box
    ((64, 48, 4), np.uint8, None),  # RGBA, exact halvings: the fused 2x2 path
    ((33, 17), np.uint8, False),  # grey 2-D
    ((20, 31, 2), np.uint16, True),  # grey + alpha, 16-bit sRGB
    ((24, 40, 3), np.float32, False),
    ((19, 9, 1), np.float64, True),  # float sRGB, converted to float32
    ((1, 13, 3), np.uint8, None),  # a single row
]


@pytest.mark.parametrize("mip_filter", parvo.MIP_FILTERS)
@pytest.mark.parametrize("shape,dtype,srgb", CASES)
@pytest.mark.parametrize("chunks,level_chunks", [(7, None), ((5, 11), (3, 8)), (16, 6), (-1, None)])
def test_chunked_pyramid_equals_the_texture_bit_for_bit(shape, dtype, srgb, mip_filter, chunks, level_chunks):
    img = _image(shape, dtype, seed=sum(shape))
    use_srgb = (np.dtype(dtype) == np.uint8 and len(shape) == 3 and shape[2] in (3, 4)) if srgb is None else srgb
    tex = Texture(img, use_srgb, mip_filter=mip_filter)
    side = chunks if isinstance(chunks, tuple) else (chunks, chunks)
    levels = pd.pyramid(da.from_array(img, chunks=side if len(shape) == 2 else (*side, -1)),
                        srgb=srgb, mip_filter=mip_filter, chunks=level_chunks)
    assert len(levels) == tex.level_count
    got = [np.asarray(lv) for lv in __import__("dask").compute(*levels)]
    for k, lv in enumerate(got):
        w, h = tex.level_size(k)
        assert lv.shape[:2] == (h, w) and lv.ndim == len(shape), (k, lv.shape)
        assert lv.dtype == (np.float32 if np.dtype(dtype) == np.float64 else dtype)
        want = tex.level(k).reshape(h, w, -1)
        have = _linear(lv, use_srgb and lv.dtype != np.float32)
        assert np.array_equal(have.view(np.uint32), want.view(np.uint32)), \
            f"level {k}: {np.count_nonzero(have != want)} texels differ"


def test_level_chunks_follow_the_request_and_tasks_read_windows_only():
    img = da.from_array(_image((96, 96, 3), np.uint8, 1), chunks=(32, 32, 3))
    levels = pd.pyramid(img, chunks=16)
    assert levels[1].chunks[:2] == ((16, 16, 16), (16, 16, 16))
    assert levels[3].chunks[:2] == ((12,), (12,))
    # Each level-1 chunk (an exact halving: a 32 x 32 window) reads the one level-0 block
    # under it, never the whole image.
    lin1 = levels[1].dask.dependencies[levels[1].name]
    (dep,) = lin1
    layer = levels[1].dask.layers[dep]
    for key in layer.keys():
        task = layer[key]
        blocks = task[1]
        assert sum(len(r) for r in blocks) <= 1, (key, blocks)


def test_tasks_pickle_small():
    img = da.from_array(_image((64, 64, 3), np.uint8, 2), chunks=(16, 16, 3))
    levels = pd.pyramid(img, mip_filter="lanczos3")
    for lv in levels[1:]:
        graph = dict(lv.__dask_graph__())
        own = {k: v for k, v in graph.items() if isinstance(k, tuple) and k[0].startswith("parvo-pyramid-")}
        assert own
        assert max(len(pickle.dumps(v)) for v in own.values()) < 2000


@pytest.mark.parametrize("bad,err,match", [
    (np.zeros((4, 4), np.uint8), TypeError, "image: expected a dask"),
    (da.zeros((4, 4), dtype=np.int32), TypeError, "image: dtype int32"),
    (da.zeros((4, 4, 5), dtype=np.uint8), ValueError, "image: 5 channels"),
    (da.zeros((4,), dtype=np.uint8), ValueError, "image: expected shape"),
])
def test_bad_images_are_named(bad, err, match):
    with pytest.raises(err, match=match):
        pd.pyramid(bad)


def test_bad_arguments_are_named():
    img = da.zeros((8, 8, 3), dtype=np.uint8)
    with pytest.raises(ValueError, match="mip_filter"):
        pd.pyramid(img, mip_filter="gauss")
    with pytest.raises(ValueError, match="chunks"):
        pd.pyramid(img, chunks=(0, 4))
    with pytest.raises(TypeError, match="srgb"):
        pd.pyramid(img, srgb="yes")


def test_native_window_checks_are_errors_not_crashes():
    src = np.zeros((4, 4, 3), np.float32)
    with pytest.raises(ValueError, match="have"):  # the window does not hold what out needs
        parvo._parvo.pyramid_downsample_window(src, (0, 0), (16, 16), "box", (4, 4, 2, 2))
    with pytest.raises(ValueError, match="out"):
        parvo._parvo.pyramid_downsample_window(src, (0, 0), (4, 4), "box", (1, 1, 4, 4))
    with pytest.raises(ValueError, match="dtype"):
        parvo._parvo.pyramid_encode(src, "int8", False)
