"""Scoring feature tracks of a rendered recording against its exact ground truth.

A track's first cam0 observation defines the scene point it follows: the point that pixel sees
(:meth:`~vinkit.render.renderer.Renderer.world_points`, exact ray casting). Every later cam0
observation is compared with that point's true projection in its frame
(:meth:`~vinkit.render.renderer.Renderer.project_visible`, occlusion included): the tracker's
*temporal* error (drift). A cam1 observation is compared with the true cam1 projection of the
point its own frame's cam0 observation sees: the *stereo* matching error, free of the drift. A track is an *outlier* when any of its
observations is more than ``outlier_px`` from the truth, or when its point is hidden there.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vinkit.datasets import FeatureTracks
from vinkit.errors import VinkitError
from vinkit.geometry.so3 import Array
from vinkit.render.sequence import RenderedSequence

#: Default error above which an observation makes its track an outlier [px].
OUTLIER_PX = 2.0


@dataclass
class TrackScore:
    """Per-observation errors of a set of tracks against the truth.

    Attributes:
        feature_id, cam_id, t_ns: (N,) the scored observations (first cam0 observations excluded:
            they define the points).
        error_px: (N,) distance to the true projection [px] (inf where the point is hidden).
        track_ids: (T,) every scored track; ``track_outlier`` (T,) bool; ``track_length`` (T,)
            frames with a cam0 observation.
    """

    feature_id: np.ndarray
    cam_id: np.ndarray
    t_ns: np.ndarray
    error_px: Array
    track_ids: np.ndarray
    track_outlier: np.ndarray
    track_length: np.ndarray

    def summary(self) -> dict[str, float | int]:
        """Median / 95th percentile errors (temporal: cam0, stereo: cam1), outlier-track share and
        track lengths; errors of outlier tracks are excluded from the medians."""
        inlier = ~np.isin(self.feature_id, self.track_ids[self.track_outlier])
        out: dict[str, float | int] = {"tracks": len(self.track_ids), "observations": len(self.error_px),
                                       "outlier_tracks": int(self.track_outlier.sum()),
                                       "outlier_track_fraction": float(np.mean(self.track_outlier))
                                       if len(self.track_ids) else float("nan")}
        for name, sel in (("temporal", self.cam_id == 0), ("stereo", self.cam_id == 1)):
            e = self.error_px[sel & inlier]
            out[f"{name}_median_px"] = float(np.median(e)) if len(e) else float("nan")
            out[f"{name}_p95_px"] = float(np.percentile(e, 95)) if len(e) else float("nan")
        out["median_track_length"] = float(np.median(self.track_length)) if len(self.track_length) else 0.0
        return out


def score_tracks(seq: RenderedSequence, tracks: FeatureTracks, outlier_px: float = OUTLIER_PX) -> TrackScore:
    """Errors of ``tracks`` (e.g. ``vinkit track``'s features.csv) against the truth of ``seq``."""
    frame_of = {int(t): k for k, t in enumerate(seq.frame_ns)}
    unknown = sorted({int(t) for t in np.unique(tracks.t_ns)} - set(frame_of))
    if unknown:
        raise VinkitError(f"{len(unknown)} track timestamps are not frames of the recording "
                          f"(first {unknown[0]})", source="tracks")
    order = np.lexsort((tracks.cam_id, tracks.t_ns))
    fid, cam, t_ns, uv = tracks.feature_id[order], tracks.cam_id[order], tracks.t_ns[order], tracks.uv[order]
    first = {}
    for i in np.flatnonzero(cam == 0):
        first.setdefault(int(fid[i]), i)
    ids = np.array(sorted(first), dtype=np.int64)
    anchor = np.array([first[int(f)] for f in ids], dtype=np.int64)
    points = np.full((len(ids), 3), np.nan)
    for t in np.unique(t_ns[anchor]):
        sel = anchor[t_ns[anchor] == t]
        k = frame_of[int(t)]
        points[np.searchsorted(ids, fid[sel])] = seq.renderer.world_points(0, *seq.camera_pose(0, seq.frame_t[k]), uv[sel])
    scored = np.setdiff1d(np.arange(len(fid)), anchor) if len(anchor) else np.arange(len(fid))
    scored = scored[np.isin(fid[scored], ids)]
    err = np.full(len(scored), np.inf)
    keys = t_ns[scored] * 4 + cam[scored]
    for key in np.unique(keys):
        sel = np.flatnonzero(keys == key)
        obs = scored[sel]
        c, k = int(cam[obs[0]]), frame_of[int(t_ns[obs[0]])]
        if c == 0:
            P = points[np.searchsorted(ids, fid[obs])]
        else:  # stereo: the point the same frame's cam0 observation sees
            left = np.flatnonzero((t_ns == t_ns[obs[0]]) & (cam == 0))
            pos = {int(f): i for f, i in zip(fid[left], left, strict=True)}
            P = np.full((len(obs), 3), np.nan)
            has = np.array([int(f) in pos for f in fid[obs]], bool)
            if has.any():
                rows = np.array([pos[int(f)] for f in fid[obs][has]])
                P[has] = seq.renderer.world_points(0, *seq.camera_pose(0, seq.frame_t[k]), uv[rows])
        true_uv, seen = seq.renderer.project_visible(c, *seq.camera_pose(c, seq.frame_t[k]), P)
        e = np.linalg.norm(uv[obs] - true_uv, axis=1)
        err[sel] = np.where(seen & np.isfinite(e), e, np.inf)
    bad = fid[scored][~(err <= outlier_px)]
    _, length = np.unique(fid[cam == 0], return_counts=True)  # same sorted ids as ``ids``
    return TrackScore(fid[scored], cam[scored], t_ns[scored], err, ids, np.isin(ids, bad), length)
