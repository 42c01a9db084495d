"""parvo on Dask: mip pyramids of images larger than one machine, chunk by chunk.

``parvo.dask.pyramid`` builds the mip pyramid of a ``dask.array`` image level
by level, each chunk of level k + 1 filtered from the window of level k its
taps reach (``parvo._parvo.pyramid_source_window``), in the native code and
with the arithmetic of ``parvo.Texture``'s own build: the levels equal the
in-memory texture's bit for bit, for every mip filter, dtype and chunking.
Levels are kept in linear float32 between stages, as the in-memory build
keeps them (rounding does not accumulate down the pyramid); each level is
returned encoded as the texture stores it.

Needs the ``dask`` extra (``pip install parvo[dask]``).
"""

from __future__ import annotations

import itertools
from typing import Any, Dict, List, Optional, Tuple, Union

import numpy as np
import numpy.typing as npt

try:
    import dask.array as da
    from dask.highlevelgraph import HighLevelGraph
    from dask.base import tokenize
except ImportError as e:  # pragma: no cover - the extra is part of the dev install
    raise ImportError("parvo.dask needs dask: pip install 'parvo[dask]'") from e

from . import _parvo
from ._texture import MIP_FILTERS, Texture, _check_name

__all__ = ["pyramid"]

AnyArray = npt.NDArray[Any]
# dask's annotations do not cover graphs built by hand nor map_blocks' function argument.
_da: Any = da
_HighLevelGraph: Any = HighLevelGraph
_Chunks = Union[None, int, Tuple[int, int]]
_STORED = {np.dtype(np.uint8): "uint8", np.dtype(np.uint16): "uint16", np.dtype(np.float32): "float32"}


def _image(arg: Any, srgb: Optional[bool]) -> Tuple["da.Array", bool, bool]:
    """(the image as a 3-D dask array of a stored dtype, srgb, whether it was 2-D)."""
    image: Any = arg
    if not isinstance(image, _da.Array):
        raise TypeError(f"image: expected a dask.array.Array, got {type(image).__name__} "
                        "(wrap a numpy array with dask.array.from_array)")
    if image.dtype == np.float64:
        image = image.astype(np.float32)  # as parvo.Texture does
    if image.dtype not in _STORED:
        raise TypeError(f"image: dtype {image.dtype} not accepted; accepted: uint8, uint16, float32, float64")
    if image.ndim not in (2, 3):
        raise ValueError(f"image: expected shape (H, W) or (H, W, C), got {image.shape}")
    grey2d = image.ndim == 2
    if grey2d:
        image = image[:, :, None]
    c = int(image.shape[2])
    if not 1 <= c <= 4:
        raise ValueError(f"image: {c} channels; accepted: 1, 2, 3 or 4")
    if image.shape[0] == 0 or image.shape[1] == 0:
        raise ValueError(f"image: zero-size image {image.shape}")
    if srgb is not None and not isinstance(srgb, (bool, np.bool_)):
        raise TypeError(f"srgb: expected None, True or False, got {type(srgb).__name__}")
    use_srgb = (image.dtype == np.uint8 and c in (3, 4)) if srgb is None else bool(srgb)
    if len(image.chunks[2]) > 1:
        image = image.rechunk({2: -1})
    return image, use_srgb, grey2d


def _chunk_side(chunks: _Chunks, image: "da.Array") -> Tuple[int, int]:
    """(rows, cols) per chunk of every level: ``chunks`` or the image's first chunk."""
    if chunks is None:
        return int(image.chunks[0][0]), int(image.chunks[1][0])
    side = (chunks, chunks) if isinstance(chunks, (int, np.integer)) else tuple(chunks)
    if len(side) != 2 or not all(isinstance(s, (int, np.integer)) and not isinstance(s, bool) and s > 0
                                 for s in side):
        raise ValueError(f"chunks: expected a positive int or (rows, cols), got {chunks!r}")
    return int(side[0]), int(side[1])


def _blocks(n: int, side: int) -> Tuple[int, ...]:
    return tuple(min(side, n - a) for a in range(0, n, side))


def _decode(block: AnyArray, srgb: bool) -> AnyArray:
    """Stored texels -> linear float32, as the texture decodes them (its own tables)."""
    return np.asarray(Texture(block, srgb, mipmaps=False).level(0), dtype=np.float32)


def _down(blocks: List[List[AnyArray]], origin: Tuple[int, int], have: Tuple[int, int, int, int],
          size: Tuple[int, int], mip_filter: str, out: Tuple[int, int, int, int]) -> AnyArray:
    """One chunk of the next level: the window ``have`` (x0, y0, w, h) cut from the blocks of
    the level above (the first at ``origin``, (x, y)), filtered natively."""
    x0, y0, w, h = have
    whole = np.concatenate([np.concatenate(r, axis=1) for r in blocks], axis=0)
    win = np.ascontiguousarray(whole[y0 - origin[1]:y0 - origin[1] + h, x0 - origin[0]:x0 - origin[0] + w])
    r: AnyArray = _parvo.pyramid_downsample_window(win, (x0, y0), size, mip_filter, out)
    return r


def _starts(chunks: Tuple[int, ...]) -> List[int]:
    return [0, *itertools.accumulate(chunks)]


def _next_level(lin: "da.Array", mip_filter: str, side: Tuple[int, int]) -> "da.Array":
    """Level k + 1 (linear float32) from level k, one task per chunk, each reading only
    the blocks of level k that its window touches."""
    h, w, c = (int(s) for s in lin.shape)
    nw, nh = max(1, w // 2), max(1, h // 2)
    rows, cols = _blocks(nh, side[0]), _blocks(nw, side[1])
    ys, xs = _starts(lin.chunks[0]), _starts(lin.chunks[1])
    name = "parvo-pyramid-" + tokenize(lin.name, mip_filter, side)
    layer: Dict[Any, Any] = {}
    for bi, (oy, oh) in enumerate(zip(_starts(rows), rows)):
        for bj, (ox, ow) in enumerate(zip(_starts(cols), cols)):
            out = (ox, oy, ow, oh)
            have = _parvo.pyramid_source_window(mip_filter, (w, h), out)
            x0, y0, hw, hh = have
            ri = [i for i in range(len(lin.chunks[0])) if ys[i] < y0 + hh and ys[i + 1] > y0]
            ci = [j for j in range(len(lin.chunks[1])) if xs[j] < x0 + hw and xs[j + 1] > x0]
            keys = [[(lin.name, i, j, 0) for j in ci] for i in ri]
            layer[(name, bi, bj, 0)] = (_down, keys, (xs[ci[0]], ys[ri[0]]), have, (w, h), mip_filter, out)
    graph = _HighLevelGraph.from_collections(name, layer, dependencies=[lin])
    r: "da.Array" = _da.Array(graph, name, (rows, cols, (c,)), dtype=np.float32, meta=np.empty((0, 0, 0), np.float32))
    return r


def pyramid(image: Any, *, srgb: Optional[bool] = None, mip_filter: str = "box",
            chunks: _Chunks = None) -> List["da.Array"]:
    """The mip pyramid of a dask image, level by level, as a list of lazy dask arrays.

    Level k + 1 has size max(1, floor(n / 2)) per axis, down to 1 x 1 (GL),
    and every level is bit for bit the level ``parvo.Texture`` builds from
    the same image in memory (``Texture(image, srgb, mip_filter=...)``):
    each of its chunks reads the window of the level above that its filter
    taps reach, and levels pass between stages as linear float32, not as
    their rounded storage.

    Parameters
    ----------
    image : dask.array.Array
        (H, W) or (H, W, C), C in 1..4; uint8, uint16, float32 or float64
        (converted to float32, as ``parvo.Texture`` does).
    srgb : bool or None, optional
        The colour channels are sRGB-encoded (filtered in linear light, stored
        encoded again). None (default): uint8 images with 3 or 4 channels
        are, as for ``parvo.warp_perspective``.
    mip_filter : str, optional
        One of ``parvo.MIP_FILTERS`` (default ``"box"``).
    chunks : int or (int, int), optional
        Rows and columns per chunk of every level after level 0 (a level
        smaller than that is one chunk). Default: the image's first chunk.

    Returns
    -------
    list of dask.array.Array
        Level 0 then every further level, with the image's dimensions (2-D
        stays 2-D) and dtype (float64 as float32): uint8 and uint16 levels
        encoded as the texture stores them (sRGB where it is), float32
        levels linear (a float sRGB image's level 0 decoded, as the texture
        keeps it).

    Raises
    ------
    TypeError
        ``image`` not a dask array, or of an unsupported dtype.
    ValueError
        A shape other than (H, W) or (H, W, 1..4); bad ``chunks``; an unknown
        ``mip_filter`` (``parvo.UnknownNameError``).
    """
    img, use_srgb, grey2d = _image(image, srgb)
    _check_name("mip_filter", mip_filter, MIP_FILTERS)
    side = _chunk_side(chunks, img)
    stored = _STORED[img.dtype]
    lin = _da.map_blocks(_decode, img, use_srgb, dtype=np.float32, meta=np.empty((0, 0, 0), np.float32))
    # Level 0 as the texture stores it: the image, except float sRGB, stored decoded.
    levels = [lin if (stored == "float32" and use_srgb) else img]
    h, w = int(img.shape[0]), int(img.shape[1])
    while w > 1 or h > 1:
        lin = _next_level(lin, mip_filter, side)
        h, w = int(lin.shape[0]), int(lin.shape[1])
        levels.append(_da.map_blocks(_parvo.pyramid_encode, lin, stored, use_srgb, dtype=img.dtype,
                                     meta=np.empty((0, 0, 0), img.dtype)))
    return [lv[:, :, 0] if grey2d else lv for lv in levels]
