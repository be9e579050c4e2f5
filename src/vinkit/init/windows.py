"""Cut a closed-form window out of recorded feature tracks: frames in ``[t0, t0 + duration]`` and
the features seen in every one of them (FnT eq. 3.6 needs the same ``N_f`` features in all ``n_i``
images)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from vinkit.datasets import FeatureTracks, ns_to_s
from vinkit.errors import VinkitError
from vinkit.geometry.so3 import Array


@dataclass(frozen=True)
class TrackWindow:
    """Images and complete tracks of one window.

    Attributes:
        t_images: (n_i,) image times [s] relative to the recording's origin.
        xy: (n_i, N_f, 2) undistorted normalised coordinates of camera ``cam_id``.
        feature_ids: (N_f,) track ids.
    """

    t_images: Array
    xy: Array
    feature_ids: np.ndarray


def track_window(
    tracks: FeatureTracks,
    t_origin_ns: int,
    t0: float,
    duration: float,
    max_images: int | None = None,
    max_features: int | None = None,
    cam_id: int = 0,
    feature_filter: Callable[[TrackWindow], np.ndarray] | None = None,
) -> TrackWindow:
    """Frames of ``cam_id`` in ``[t0, t0 + duration]`` [s] and the features tracked through all of them.

    ``max_images`` keeps that many frames evenly spread (first and last included);
    ``feature_filter`` (a window of every complete track -> (N,) bool keep mask, e.g. an IMU-aided
    RANSAC) removes tracks first, then ``max_features`` keeps the longest-lived of the rest. Raises :class:`VinkitError` naming the window when fewer than
    two frames or no complete track remain.
    """
    if not (np.isfinite(t0) and np.isfinite(duration) and duration > 0.0):
        raise VinkitError(f"--t0/--duration must be finite with duration > 0, got t0={t0!r}, duration={duration!r}")
    for name, value, least in (("max_images", max_images, 2), ("max_features", max_features, 1)):
        if value is not None and (int(value) != value or value < least):
            raise VinkitError(f"--{name.replace('_', '-')} must be a whole number >= {least}, got {value!r}")
    sel = tracks.cam_id == cam_id
    t_obs = ns_to_s(tracks.t_ns[sel], t_origin_ns)
    ids, xy = tracks.feature_id[sel], tracks.xy[sel]
    frames = np.unique(t_obs[(t_obs >= t0 - 1e-9) & (t_obs <= t0 + duration + 1e-9)])
    if frames.size < 2:
        raise VinkitError(
            f"window [{t0:.3f}, {t0 + duration:.3f}] s holds {frames.size} frame(s) of cam{cam_id}; need >= 2"
        )
    if max_images is not None and frames.size > max_images:
        frames = frames[np.unique(np.round(np.linspace(0, frames.size - 1, max_images)).astype(int))]
    in_window = np.isin(t_obs, frames) & np.all(np.isfinite(xy), axis=1)
    uid, counts = np.unique(ids[in_window], return_counts=True)
    complete = uid[counts == frames.size]
    if complete.size == 0:
        raise VinkitError(
            f"no feature of cam{cam_id} is tracked through all {frames.size} frames of "
            f"[{t0:.3f}, {t0 + duration:.3f}] s; shorten the window or lower the number of images"
        )
    out = np.empty((frames.size, complete.size, 2))
    for j, tf in enumerate(frames):
        m = in_window & (np.abs(t_obs - tf) < 1e-9)
        order = {f: k for k, f in enumerate(ids[m])}
        rows = np.flatnonzero(m)
        out[j] = xy[rows[[order[f] for f in complete]]]
    keep = np.ones(complete.size, bool)
    if feature_filter is not None:
        keep = np.asarray(feature_filter(TrackWindow(frames, out, complete)), bool)
        if not keep.any():
            raise VinkitError(f"none of the {complete.size} complete tracks of [{t0:.3f}, {t0 + duration:.3f}] s "
                              "passes the feature filter (outlier test)")
    if max_features is not None and keep.sum() > max_features:
        life = np.array([np.sum(ids == f) for f in complete[keep]])
        keep[np.flatnonzero(keep)[np.argsort(-life, kind="stable")[max_features:]]] = False
    return TrackWindow(frames, out[:, keep], complete[keep])
