"""Scenes of textured rectangles: rooms, corridors and boxes sized to a trajectory, or a YAML file.

A scene is a list of one-sided rectangles (:class:`Quad`) in the world frame W (z up,
``../shared/CONVENTIONS.md``): corner ``origin``, unit edge directions ``e_u``, ``e_v`` with
lengths ``size = (L_u, L_v)`` [m] and the normal ``n = e_u x e_v`` pointing to the side that is
seen (into the room for walls, outwards for boxes). Each quad carries its texture (an index into
the scene's texture list), the texel size [m], a texture offset [texels] and an albedo factor.

Named scenes, all sized to the trajectory's positions (sampled at 10 Hz):

* ``room``: the six faces of the path's bounding box grown by ``margin`` (3 m, the same box as the
  features-only simulator's ``walls`` landmarks, so both see the same geometry);
* ``corridor``: the same box grown by only 1 m: close walls along a hand-held path;
* ``boxes``: ``room`` plus ``n_boxes`` boxes on the floor, kept at least ``clearance`` from the path.

YAML scene (``--scene FILE.yaml``)::

    room: {min: [x, y, z], max: [x, y, z]}      # optional: the enclosing box [m]
    boxes: [{min: [...], max: [...]}, ...]       # optional: solid boxes [m]
    planes:                                      # optional: free rectangles
      - {origin: [x, y, z], u: [ux, uy, uz], v: [vx, vy, vz], size: [Lu, Lv]}
    texel_size: 0.006                            # optional [m]; default from the room's size
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from vinkit.datasets.yamlfile import load_yaml_mapping
from vinkit.errors import VinkitError
from vinkit.geometry.so3 import Array

#: Named scenes of :func:`make_scene`.
SCENE_NAMES = ("room", "corridor", "boxes")


@dataclass(frozen=True)
class Quad:
    """A one-sided textured rectangle (module docstring); ``e_u``, ``e_v`` orthonormal."""

    origin: Array
    e_u: Array
    e_v: Array
    size: tuple[float, float]
    texture: int = 0
    texel: float = 0.005
    offset: tuple[float, float] = (0.0, 0.0)
    albedo: float = 1.0

    @property
    def normal(self) -> Array:
        """Unit normal ``e_u x e_v`` towards the side that is seen."""
        return np.cross(self.e_u, self.e_v)

    def corners(self) -> Array:
        """The four corners (4, 3) [m] in W, counter-clockwise seen from the front."""
        u, v = self.e_u * self.size[0], self.e_v * self.size[1]
        return np.array([self.origin, self.origin + u, self.origin + u + v, self.origin + v])


@dataclass
class Scene:
    """Textured rectangles, the solid boxes among them and the enclosing room (for path checks).

    Attributes:
        quads: every rectangle that is rendered.
        room: ``(lo, hi)`` corners of the enclosing box [m], or None (open scene).
        boxes: ``(lo, hi)`` of every solid box [m].
        n_textures: how many textures the quads index.
        planes: the free rectangles (``origin, u, v, size``) of a YAML scene.
    """

    quads: list[Quad]
    room: tuple[Array, Array] | None = None
    boxes: list[tuple[Array, Array]] = field(default_factory=list)
    n_textures: int = 1
    planes: list[dict] = field(default_factory=list)

    def corner_points(self) -> Array:
        """Distinct corners (M, 3) [m] of every quad: the scene's geometric landmarks."""
        pts = np.vstack([q.corners() for q in self.quads]) if self.quads else np.zeros((0, 3))
        return np.unique(np.round(pts, 9), axis=0)

    def check_path(self, p_W: Array, t: Array, clearance: float = 0.1) -> None:
        """Raise :class:`VinkitError` when a position ``p_W`` (N, 3) [m] at times ``t`` [s] leaves the
        room or enters a box (with ``clearance`` [m]): a camera there would see nothing sensible."""
        p_W = np.asarray(p_W, float)
        if self.room is not None:
            lo, hi = self.room
            out = np.any((p_W < lo + clearance) | (p_W > hi - clearance), axis=1)
            if out.any():
                k = int(np.argmax(out))
                raise VinkitError(f"the trajectory leaves the scene's room [{_fmt(lo)}]..[{_fmt(hi)}] m at "
                                  f"t = {t[k]:.2f} s (position [{_fmt(p_W[k])}] m, clearance {clearance} m)",
                                  source="--scene")
        for b, (lo, hi) in enumerate(self.boxes):
            inside = np.all((p_W > lo - clearance) & (p_W < hi + clearance), axis=1)
            if inside.any():
                k = int(np.argmax(inside))
                raise VinkitError(f"the trajectory passes through box {b} [{_fmt(lo)}]..[{_fmt(hi)}] m at "
                                  f"t = {t[k]:.2f} s (position [{_fmt(p_W[k])}] m)", source="--scene")


def _fmt(x: Array) -> str:
    return ", ".join(f"{v:.2f}" for v in np.asarray(x, float))


def box_quads(lo: Array, hi: Array, inward: bool, texel: float, rng: np.random.Generator,
              n_textures: int) -> list[Quad]:
    """The six faces of the axis-aligned box ``[lo, hi]`` [m], normals inwards (a room) or outwards
    (a solid box); each face gets a random texture, offset and albedo from ``rng``."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    size = hi - lo
    quads = []
    for axis in range(3):
        a1, a2 = (axis + 1) % 3, (axis + 2) % 3
        for side in (0, 1):
            origin = lo.copy()
            origin[axis] = hi[axis] if side else lo[axis]
            e1, e2 = np.eye(3)[a1], np.eye(3)[a2]
            # e1 x e2 = +e_axis: keep that order where the wanted normal is +e_axis.
            plus = (side == 0) == inward
            eu, ev, lu, lv = (e1, e2, size[a1], size[a2]) if plus else (e2, e1, size[a2], size[a1])
            quads.append(Quad(origin, eu, ev, (float(lu), float(lv)), int(rng.integers(n_textures)), texel,
                              tuple(rng.uniform(0, 512, 2)), float(rng.uniform(0.6, 1.0))))
    return quads


def texel_for(lo: Array, hi: Array, focal_px: float = 458.0) -> float:
    """Texel size [m] that matches one pixel at a typical viewing distance in the box ``[lo, hi]``
    (a quarter of its mean side), so that walls show detail at the pixel scale."""
    depth = 0.25 * float(np.mean(np.asarray(hi, float) - np.asarray(lo, float)))
    return max(depth / focal_px, 1e-3)


def make_scene(name: str, p_W: Array, seed: int = 0, n_textures: int = 1, n_boxes: int = 6,
               clearance: float = 0.6) -> Scene:
    """The named scene (module docstring) around the positions ``p_W`` (N, 3) [m]."""
    if name not in SCENE_NAMES:
        raise VinkitError(f"unknown scene {name!r}; expected one of {list(SCENE_NAMES)} or a .yaml file",
                          source="--scene")
    # Placement and looks draw from separate streams, so that the scene written as YAML
    # (:func:`scene_to_dict`) loads back with the very same textures (:func:`load_scene`).
    place_seed, look_seed = np.random.SeedSequence(seed).spawn(2)
    margin = 1.0 if name == "corridor" else 3.0
    lo, hi = p_W.min(axis=0) - margin, p_W.max(axis=0) + margin
    boxes = _place_boxes(p_W, lo, hi, n_boxes, clearance, np.random.default_rng(place_seed)) if name == "boxes" else []
    return _build((lo, hi), boxes, [], texel_for(lo, hi), np.random.default_rng(look_seed), n_textures)


def _build(room: tuple[Array, Array] | None, boxes: list[tuple[Array, Array]], planes: list[dict],
           texel: float, rng: np.random.Generator, n_textures: int) -> Scene:
    """Quads of the room, the boxes and the free planes, in that order, looks drawn from ``rng``."""
    quads = box_quads(*room, True, texel, rng, n_textures) if room is not None else []
    for blo, bhi in boxes:
        quads += box_quads(blo, bhi, False, texel, rng, n_textures)
    for pl in planes:
        quads.append(Quad(pl["origin"], pl["u"], pl["v"], pl["size"], int(rng.integers(n_textures)), texel,
                          tuple(rng.uniform(0, 512, 2)), float(rng.uniform(0.6, 1.0))))
    return Scene(quads, room, boxes, n_textures, planes)


def scene_to_dict(scene: Scene) -> dict:
    """The scene in the YAML format of the module docstring (what :func:`load_scene` reads)."""
    def box(b):
        return {"min": np.asarray(b[0]).tolist(), "max": np.asarray(b[1]).tolist()}
    out: dict = {}
    if scene.room is not None:
        out["room"] = box(scene.room)
    if scene.boxes:
        out["boxes"] = [box(b) for b in scene.boxes]
    if scene.planes:
        out["planes"] = [{"origin": np.asarray(p["origin"]).tolist(), "u": np.asarray(p["u"]).tolist(),
                          "v": np.asarray(p["v"]).tolist(), "size": list(p["size"])} for p in scene.planes]
    out["texel_size"] = float(scene.quads[0].texel) if scene.quads else None
    return out


def _place_boxes(p_W: Array, lo: Array, hi: Array, n: int, clearance: float,
                 rng: np.random.Generator) -> list[tuple[Array, Array]]:
    """Up to ``n`` boxes standing on the floor, none closer than ``clearance`` to the path."""
    boxes: list[tuple[Array, Array]] = []
    for _ in range(50 * n):
        if len(boxes) == n:
            break
        size = rng.uniform(0.4, 1.2, 3)
        size[2] = rng.uniform(0.5, 1.5)
        base = rng.uniform(lo[:2] + 0.2, hi[:2] - 0.2 - size[:2])
        blo = np.array([base[0], base[1], lo[2]])
        bhi = blo + size
        d = np.maximum(np.maximum(blo - p_W, p_W - bhi), 0.0)
        if np.min(np.linalg.norm(d, axis=1)) >= clearance:
            boxes.append((blo, bhi))
    return boxes


def load_scene(path: str | Path, p_W: Array, seed: int = 0, n_textures: int = 1) -> Scene:
    """Scene from a YAML file (module docstring); errors name the file and the key."""
    path = Path(path)
    data = load_yaml_mapping(path, "scene file")
    if not set(data) & {"room", "boxes", "planes"}:
        raise VinkitError("expected a mapping with 'room', 'boxes' and/or 'planes'", source=path)
    unknown = sorted(set(data) - {"room", "boxes", "planes", "texel_size"})
    if unknown:
        raise VinkitError(f"unknown keys {unknown}; expected room, boxes, planes, texel_size", source=path)
    room = _box(data["room"], path, "room") if data.get("room") is not None else None
    boxes = [_box(b, path, f"boxes[{i}]") for i, b in enumerate(data.get("boxes") or [])]
    planes = [_plane(pl, path, f"planes[{i}]") for i, pl in enumerate(data.get("planes") or [])]
    ref = room if room is not None else (p_W.min(axis=0) - 3.0, p_W.max(axis=0) + 3.0)
    try:
        texel = float(data.get("texel_size") or texel_for(*ref))
    except (TypeError, ValueError):
        texel = float("nan")
    if not texel > 0:
        raise VinkitError(f"texel_size must be a number > 0 [m], got {data.get('texel_size')!r}", source=path)
    _, look_seed = np.random.SeedSequence(seed).spawn(2)
    return _build(room, boxes, planes, texel, np.random.default_rng(look_seed), n_textures)


def _vec(value, n: int, path: Path, key: str) -> Array:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        arr = np.zeros(0)
    if arr.shape != (n,) or not np.all(np.isfinite(arr)):
        raise VinkitError(f"{key}: expected {n} finite numbers, got {value!r}", source=path)
    return arr


def _box(value, path: Path, key: str) -> tuple[Array, Array]:
    if not isinstance(value, dict) or set(value) != {"min", "max"}:
        raise VinkitError(f"{key}: expected {{min: [x, y, z], max: [x, y, z]}}, got {value!r}", source=path)
    lo, hi = _vec(value["min"], 3, path, f"{key}.min"), _vec(value["max"], 3, path, f"{key}.max")
    if not np.all(hi > lo):
        raise VinkitError(f"{key}: expected max > min on every axis, got {lo.tolist()}..{hi.tolist()}", source=path)
    return lo, hi


def _plane(value, path: Path, key: str) -> dict:
    if not isinstance(value, dict) or set(value) != {"origin", "u", "v", "size"}:
        raise VinkitError(f"{key}: expected {{origin, u, v, size}}, got {value!r}", source=path)
    u, v = _vec(value["u"], 3, path, f"{key}.u"), _vec(value["v"], 3, path, f"{key}.v")
    size = _vec(value["size"], 2, path, f"{key}.size")
    nu, nv = np.linalg.norm(u), np.linalg.norm(v)
    if nu == 0 or nv == 0 or abs(u @ v) > 1e-6 * nu * nv or not np.all(size > 0):
        raise VinkitError(f"{key}: u and v must be non-zero and orthogonal, size > 0", source=path)
    return {"origin": _vec(value["origin"], 3, path, f"{key}.origin"), "u": u / nu, "v": v / nv,
            "size": (float(size[0]), float(size[1]))}
