"""Textures for the renderer: real EuRoC frames, procedural patterns, packed as mip-map pyramids.

Every texture is a square ``TEXTURE_SIZE`` grey image in ``[0, 1]`` that tiles (the lookup wraps
around). Sources, in this order:

* the real EuRoC V1_01 frames of the shared data (``euroc_v101_start/mav0/cam{0,1}/data``): square
  crops of a few frames at their native scale, so walls show the real room's texture statistics;
* procedural ones (:func:`procedural_texture`): band-limited fractal noise with blobs and lines,
  seeded, so every corner of a wall is distinct enough for a KLT tracker;
* or every image of ``--texture-dir`` instead.

:class:`TextureAtlas` holds all pyramids in one flat ``float32`` array (``level l`` of texture
``k`` starts at ``offsets[k, l]`` and is ``TEXTURE_SIZE >> l`` wide), so that one compiled kernel
can sample any of them trilinearly (:mod:`vinkit.render.raster`). Each level is the 2x2 box mean
of the one below (``cv2.INTER_AREA``), which is what keeps minified walls free of aliasing.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from vinkit.errors import VinkitError

#: Side of every texture [texels] (a power of two, so that every mip level halves exactly).
TEXTURE_SIZE = 512
#: Smallest mip level side [texels].
_MIN_LEVEL = 4
_IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".pgm")


def procedural_texture(rng: np.random.Generator, size: int = TEXTURE_SIZE) -> np.ndarray:
    """A tiling grey texture (size, size) in [0, 1]: fractal noise (octaves of wrapped, smoothed
    white noise) plus random discs and bars, contrast-stretched."""
    img = np.zeros((size, size))
    for octave in range(2, 8):
        cells = 2 ** octave
        noise = rng.standard_normal((cells, cells))
        img += cv2.resize(np.tile(noise, (3, 3)), (3 * size, 3 * size),
                          interpolation=cv2.INTER_CUBIC)[size:2 * size, size:2 * size] * 0.7 ** octave
    canvas = np.zeros((size, size))
    for _ in range(int(rng.integers(20, 40))):
        c = tuple(int(v) for v in rng.integers(0, size, 2))
        value = float(rng.uniform(-1, 1))
        if rng.random() < 0.5:
            cv2.circle(canvas, c, int(rng.integers(4, size // 10)), value, -1, cv2.LINE_AA)
        else:
            d = rng.integers(-size // 6, size // 6, 2)
            cv2.line(canvas, c, (c[0] + int(d[0]), c[1] + int(d[1])), value, int(rng.integers(2, 8)), cv2.LINE_AA)
    img = img / (np.std(img) + 1e-12) + 1.5 * cv2.GaussianBlur(canvas, (0, 0), 1.0)
    lo, hi = np.percentile(img, [1, 99])
    return np.clip((img - lo) / (hi - lo), 0.0, 1.0)


def _square(img: np.ndarray, size: int) -> np.ndarray:
    """The centre square of a grey image, resized to (size, size), in [0, 1]."""
    h, w = img.shape[:2]
    s = min(h, w)
    crop = img[(h - s) // 2:(h - s) // 2 + s, (w - s) // 2:(w - s) // 2 + s]
    return cv2.resize(crop.astype(np.float64) / 255.0, (size, size), interpolation=cv2.INTER_AREA)


def euroc_textures(shared: Path | None, count: int = 4, size: int = TEXTURE_SIZE) -> list[np.ndarray]:
    """Square crops of real EuRoC frames from the shared data (empty when it is not there)."""
    if shared is None:
        return []
    files = []
    for cam in ("cam0", "cam1"):
        folder = shared / "data" / "euroc_v101_start" / "mav0" / cam / "data"
        files += sorted(folder.glob("*.png"))[:: 40] if folder.is_dir() else []
    out = []
    for f in files[:count]:
        img = cv2.imread(str(f), cv2.IMREAD_GRAYSCALE)
        if img is not None:
            h, w = img.shape
            # Two crops per frame (left and right squares), at the frame's own scale.
            out += [_square(img[:, :h], size), _square(img[:, w - h:], size)]
    return out[:count]


def textures_from_dir(folder: str | Path, size: int = TEXTURE_SIZE) -> list[np.ndarray]:
    """Every image of ``folder`` as a square grey texture; :class:`VinkitError` when there is none."""
    folder = Path(folder)
    if not folder.is_dir():
        raise VinkitError("not a folder", source=f"--texture-dir {folder}")
    out = []
    for f in sorted(folder.iterdir()):
        if f.suffix.lower() in _IMAGE_SUFFIXES:
            img = cv2.imread(str(f), cv2.IMREAD_GRAYSCALE)
            if img is None:
                raise VinkitError("cannot be read as an image", source=f)
            out.append(_square(img, size))
    if not out:
        raise VinkitError(f"holds no image ({', '.join(_IMAGE_SUFFIXES)})", source=f"--texture-dir {folder}")
    return out


@dataclass(frozen=True)
class TextureAtlas:
    """Mip pyramids of square textures in one flat array (module docstring).

    Attributes:
        data: all levels of all textures, ``float32``.
        offsets: (K, L) start of level ``l`` of texture ``k`` in ``data``.
        n_levels: number of levels ``L`` (the same for every texture).
        size: side of level 0 [texels].
    """

    data: np.ndarray
    offsets: np.ndarray
    n_levels: int
    size: int

    @classmethod
    def build(cls, textures: list[np.ndarray]) -> TextureAtlas:
        """Pyramids of ``textures`` (each (size, size), the same size, a power of two)."""
        if not textures:
            raise VinkitError("no texture to render with")
        size = textures[0].shape[0]
        if any(t.shape != (size, size) for t in textures) or size & (size - 1):
            raise VinkitError(f"textures must all be square with a power-of-two side, got "
                              f"{sorted({t.shape for t in textures})}")
        n_levels = int(np.log2(size // _MIN_LEVEL)) + 1
        chunks, offsets, pos = [], np.zeros((len(textures), n_levels), np.int64), 0
        for k, tex in enumerate(textures):
            level = np.asarray(tex, np.float32)
            for lv in range(n_levels):
                offsets[k, lv] = pos
                chunks.append(level.ravel())
                pos += level.size
                s = level.shape[0] // 2
                level = cv2.resize(level, (s, s), interpolation=cv2.INTER_AREA) if s >= _MIN_LEVEL else level
        return cls(np.concatenate(chunks), offsets, n_levels, size)


def default_textures(shared: Path | None, seed: int, n_procedural: int = 4,
                     texture_dir: str | Path | None = None) -> list[np.ndarray]:
    """``--texture-dir``'s images, else the EuRoC crops plus ``n_procedural`` seeded patterns."""
    if texture_dir is not None:
        return textures_from_dir(texture_dir)
    rng = np.random.default_rng(seed)
    return euroc_textures(shared) + [procedural_texture(rng) for _ in range(n_procedural)]
