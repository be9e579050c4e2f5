"""Rerun (``rerun-sdk``) recordings of an estimated trajectory, its landmarks and the ground truth.

Optional output of ``vinkit run --rerun FILE.rrd``; open it with ``rerun FILE.rrd``. Entities
(world frame W, metres; one timeline ``time`` in seconds from the first pose):

* ``world/body``: the body (IMU) pose ``T_WB`` at each frame (``Transform3D``, Hamilton ``q_WB``);
* ``world/landmarks``: the landmarks in the window at each frame (``Points3D``);
* ``world/estimate``: the whole estimated path (static ``LineStrips3D``);
* ``world/ground_truth``: the ground-truth path when given (static, already aligned by the caller);
* ``world/keyframes``: keyframe positions when given (static ``Points3D``);
* ``world/graph/<name>``: edges of a pose graph when given, one entity per kind of edge (e.g. the
  keyframe chain and the accepted loop closures of the direct VINS), each a static ``LineStrips3D``
  of two-point segments.

``rerun-sdk`` is in the ``viz`` extra (``pip install 'vinkit[viz]'``, ~170 MB), not a core
dependency; without it :func:`write_rerun` raises :class:`VinkitError` saying so.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from vinkit.errors import VinkitError
from vinkit.geometry import rot_to_quat
from vinkit.geometry.so3 import Array

#: Edge colours (RGB) of :func:`write_rerun`'s ``edges``, in order.
_PALETTE = ((160, 160, 160), (255, 80, 80), (80, 200, 80), (240, 180, 40))


def require_rerun():
    """The ``rerun`` module, or :class:`VinkitError` saying how to install it (call before long work)."""
    try:
        import rerun
    except ImportError as exc:
        raise VinkitError("writing a Rerun recording needs rerun-sdk: pip install 'vinkit[viz]'",
                          source="--rerun") from exc
    return rerun


def write_rerun(
    path: str | Path,
    t: Array,
    R_WB: Array,
    p_WB: Array,
    landmarks: Sequence[Array] | None = None,
    ground_truth: Array | None = None,
    name: str = "vinkit",
    keyframes: Array | None = None,
    edges: Mapping[str, Array] | None = None,
) -> Path:
    """Write a ``.rrd`` recording (module docstring) and return its path.

    Args:
        t: (N,) pose times [s] (any origin; the timeline starts at ``t[0]``).
        R_WB, p_WB: (N, 3, 3) and (N, 3) body poses in W.
        landmarks: per pose, an (M_k, 3) array of landmark positions in W [m], or None.
        ground_truth: (K, 3) ground-truth positions in W [m], or None.
        name: the recording's application id.
        keyframes: (K, 3) keyframe positions in W [m], or None.
        edges: per kind of edge, an (M, 2, 3) array of segments (start and end positions in W [m]),
            or None; the colour of kind ``i`` is the ``i``-th of a fixed palette.
    """
    rr = require_rerun()
    t, R_WB, p_WB = np.asarray(t, float), np.asarray(R_WB, float), np.asarray(p_WB, float)
    if t.ndim != 1 or R_WB.shape != (len(t), 3, 3) or p_WB.shape != (len(t), 3):
        raise VinkitError(f"expected t (N,), R_WB (N,3,3), p_WB (N,3); got {t.shape}, {R_WB.shape}, {p_WB.shape}")
    if landmarks is not None and len(landmarks) != len(t):
        raise VinkitError(f"landmarks must have one entry per pose ({len(t)}), got {len(landmarks)}")
    segs = {k: np.asarray(v, float).reshape(-1, 2, 3) for k, v in (edges or {}).items()}
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    rec = rr.RecordingStream(name)
    rec.save(str(path))
    rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    rec.log("world/estimate", rr.LineStrips3D([p_WB]), static=True)
    if ground_truth is not None:
        rec.log("world/ground_truth", rr.LineStrips3D([np.asarray(ground_truth, float)], colors=[[80, 80, 255]]),
                static=True)
    if keyframes is not None:
        rec.log("world/keyframes", rr.Points3D(np.asarray(keyframes, float).reshape(-1, 3), radii=0.03), static=True)
    for i, (kind, seg) in enumerate(segs.items()):
        rec.log(f"world/graph/{kind}", rr.LineStrips3D(list(seg), colors=[_PALETTE[i % len(_PALETTE)]]), static=True)
    q = np.array([rot_to_quat(Rk) for Rk in R_WB])  # Hamilton [w, x, y, z]
    for k in range(len(t)):
        rec.set_time("time", duration=float(t[k] - t[0]))
        rec.log("world/body", rr.Transform3D(translation=p_WB[k], quaternion=rr.Quaternion(xyzw=np.roll(q[k], -1))))
        if landmarks is not None:
            rec.log("world/landmarks", rr.Points3D(np.asarray(landmarks[k], float).reshape(-1, 3)))
    rec.flush()
    rec.disconnect()
    return path
