"""Landmark maps around a trajectory: random box, room/corridor walls, or points spawned in view.

A generator is a small frozen dataclass (so ``sim.yaml`` can record it) with
``initial(traj, rng) -> (M, 3)`` world points [m] and ``spawn_depth``: when not None,
:func:`vinkit.sim.simulate_features` creates new points in the camera's view, at depths drawn
uniformly in ``spawn_depth`` [m], whenever fewer than the requested features are visible.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vinkit.errors import VinkitError
from vinkit.geometry.so3 import Array
from vinkit.sim.trajectory import Trajectory


def path_bounds(traj: Trajectory, margin: float, rate_hz: float = 10.0) -> tuple[Array, Array]:
    """Axis-aligned box of the trajectory positions (sampled at ``rate_hz``) grown by ``margin`` [m]."""
    p = traj.state(traj.sample_times(rate_hz)).p_W
    return p.min(axis=0) - margin, p.max(axis=0) + margin


def _check(n: int, margin: float, spawn_depth: tuple[float, float] | None) -> None:
    if int(n) != n or n < 0:
        raise VinkitError(f"expected a whole number >= 0, got {n!r}", source="n")
    if not np.isfinite(margin) or margin < 0:
        raise VinkitError(f"expected a finite margin >= 0 [m], got {margin!r}", source="margin")
    if spawn_depth is not None and not 0 < spawn_depth[0] < spawn_depth[1]:
        raise VinkitError(f"expected (min, max) with 0 < min < max [m], got {spawn_depth!r}",
                          source="spawn_depth")


@dataclass(frozen=True)
class BoxLandmarks:
    """``n`` points uniform in the path's bounding box grown by ``margin`` [m]."""

    n: int = 2000
    margin: float = 3.0
    spawn_depth: tuple[float, float] | None = None

    def __post_init__(self) -> None:
        _check(self.n, self.margin, self.spawn_depth)

    def initial(self, traj: Trajectory, rng: np.random.Generator) -> Array:
        lo, hi = path_bounds(traj, self.margin)
        return rng.uniform(lo, hi, size=(int(self.n), 3))


@dataclass(frozen=True)
class WallLandmarks:
    """``n`` points on the six faces (walls, floor, ceiling) of the path's box grown by ``margin``.

    A room (EuRoC's Vicon room) or, for a long thin path, a corridor; faces get points in
    proportion to their area.
    """

    n: int = 3000
    margin: float = 3.0
    spawn_depth: tuple[float, float] | None = None

    def __post_init__(self) -> None:
        _check(self.n, self.margin, self.spawn_depth)

    def initial(self, traj: Trajectory, rng: np.random.Generator) -> Array:
        lo, hi = path_bounds(traj, self.margin)
        size = hi - lo
        # Face f = (axis, side): the two in-plane axes span an area size[a1] * size[a2].
        faces = [(axis, side) for axis in range(3) for side in (0, 1)]
        area = np.array([np.prod(np.delete(size, axis)) for axis, _ in faces])
        which = rng.choice(len(faces), size=int(self.n), p=area / area.sum())
        pts = rng.uniform(lo, hi, size=(int(self.n), 3))
        for f, (axis, side) in enumerate(faces):
            pts[which == f, axis] = hi[axis] if side else lo[axis]
        return pts


@dataclass(frozen=True)
class FrustumLandmarks:
    """No initial map: every feature is a new point spawned in view at a depth in ``spawn_depth``."""

    spawn_depth: tuple[float, float] = (1.0, 8.0)

    def __post_init__(self) -> None:
        _check(0, 0.0, self.spawn_depth)

    def initial(self, traj: Trajectory, rng: np.random.Generator) -> Array:
        return np.zeros((0, 3))


LandmarkGenerator = BoxLandmarks | WallLandmarks | FrustumLandmarks

LANDMARK_GENERATORS = {"box": BoxLandmarks, "walls": WallLandmarks, "frustum": FrustumLandmarks}
