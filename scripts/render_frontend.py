"""The visual front end in motion, scored against the exact truth of rendered sequences (issue 14).

For each path: ``vinkit render`` (20 Hz stereo, 200 Hz IMU, the default room scene, 1.8 DN image
noise) of ``--duration`` seconds, the front end (:func:`vinkit.vision.frontend.track_euroc`, IMU
aided, as ``vinkit track`` runs it), and :func:`vinkit.render.truth.score_tracks`: temporal error
(drift against the point a track's first observation sees), stereo error, share of outlier tracks
(any observation > 2 px off), median track length; the same split by track age.

Outlier rejection against the truth: on ``--pairs`` frame pairs ``(k, k + --gap)`` the cam0
correspondences of the tracks seen in both, of which ``--outlier-rate`` are replaced by random
pixels (wrong associations). A correspondence is a true inlier when its second point lies within
1 px of the true projection of what its first point sees, a true outlier beyond 3 px (ambiguous
ones are not counted). Each method keeps what it calls inliers; precision = true inliers among
those kept, recall = kept share of the true inliers. Methods: vinkit's IMU-aided 2-point and
1-point RANSAC (FnT Sec. 4.3; the rotation from the gyroscope, the 1-point motion plane normal =
the true vertical in the camera), OpenCV's 5-point (``findEssentialMat``) and 8-point
(``findFundamentalMat``), all at the tracker's 1.5 px threshold.

    .venv/bin/python scripts/render_frontend.py [--duration 30] [--work /tmp/vinkit_render] [--json F]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from vinkit.datasets import load_euroc, shared_dir
from vinkit.render.sequence import RenderConfig, RenderedSequence, load_rendered, render_dataset
from vinkit.render.truth import score_tracks
from vinkit.threads import limit_threads
from vinkit.vision.frontend import gyro_camera_rotations, track_euroc
from vinkit.vision.ransac import ransac_1pt, ransac_2pt, ransac_5pt, ransac_8pt
from vinkit.vision.tracker import TrackerConfig

PATHS = {"euroc_V1_01_easy": 20.0, "udel_gore": 2.1}
AGES = ((1, 5), (5, 10), (10, 20), (20, 40), (40, 10**6))


def rendered(path: str, t_offset: float, duration: float, work: Path, cam_rate: float = 20.0) -> Path:
    """The rendered folder of ``path`` (made once; reused while its ``render.yaml`` matches)."""
    config = RenderConfig(trajectory=path, t_offset=t_offset, duration=duration, cam_rate=cam_rate)
    out = work / f"{path}_{t_offset:g}_{duration:g}_{cam_rate:g}"
    if not ((out / "render.yaml").is_file() and RenderConfig.from_yaml(out / "render.yaml") == config):
        tic = time.perf_counter()
        render_dataset(config, out)
        print(f"   rendered {out} in {time.perf_counter() - tic:.0f} s", flush=True)
    return out


def _age_table(score, tracks) -> list[dict]:
    first = {}
    for f, t, c in zip(tracks.feature_id, tracks.t_ns, tracks.cam_id, strict=True):
        if c == 0:
            first[int(f)] = min(first.get(int(f), int(t)), int(t))
    sel = score.cam_id == 0
    frame_ns = np.median(np.diff(np.unique(tracks.t_ns)))
    age = np.array([(t - first[int(f)]) / frame_ns for f, t in zip(score.feature_id[sel], score.t_ns[sel],
                                                                    strict=True)])
    err = score.error_px[sel]
    rows = []
    for a0, a1 in AGES:
        m = (age >= a0) & (age < a1)
        if m.any():
            rows.append({"age_frames": f"{a0}-{a1 - 1}" if a1 < 10**6 else f">={a0}", "n": int(m.sum()),
                         "median_px": float(np.median(err[m])), "over_2px": float(np.mean(~(err[m] <= 2.0)))})
    return rows


def ransac_study(seq: RenderedSequence, folder: Path, tracks, pairs: int, gap: int, outlier_rate: float,
                 seed: int = 0) -> dict:
    """Precision / recall of the four outlier rejections against the truth (module docstring)."""
    rng = np.random.default_rng(seed)
    ds = load_euroc(folder, load_ground_truth=False)
    cam = seq.renderer.cams[0].model
    left = tracks.select(tracks.cam_id == 0)
    stamps = seq.frame_ns
    ks = np.linspace(0, len(stamps) - 1 - gap, pairs).astype(int)
    thr = TrackerConfig().ransac_threshold / cam.focal
    counts = {m: np.zeros(3) for m in ("2pt (IMU)", "1pt (IMU, planar)", "5pt (OpenCV)", "8pt (OpenCV)")}
    t_pairs = np.array([[seq.frame_t[k], seq.frame_t[k + gap]] for k in ks])
    for k, (ta, tb) in zip(ks, t_pairs, strict=True):
        a = left.select(left.t_ns == stamps[k])
        b = left.select(left.t_ns == stamps[k + gap])
        common, ia, ib = np.intersect1d(a.feature_id, b.feature_id, return_indices=True)
        if len(common) < 20:
            continue
        uv_a, uv_b = a.uv[ia], b.uv[ib].copy()
        wrong = rng.random(len(common)) < outlier_rate
        uv_b[wrong] = rng.uniform([0, 0], np.asarray(cam.resolution) - 1, (int(wrong.sum()), 2))
        P = seq.renderer.world_points(0, *seq.camera_pose(0, ta), uv_a)
        true_b, seen = seq.renderer.project_visible(0, *seq.camera_pose(0, tb), P)
        err = np.where(seen, np.linalg.norm(uv_b - true_b, axis=1), np.inf)
        inlier, outlier = err < 1.0, err > 3.0
        xa, xb = cam.undistort(uv_a), cam.undistort(uv_b)
        R_ba = gyro_camera_rotations(ds.imu, np.array([ta, tb]), None, cam.T_BC)[1]
        R_WC_b, _ = seq.camera_pose(0, tb)
        up = R_WC_b.T @ np.array([0.0, 0.0, 1.0])
        results = {"2pt (IMU)": ransac_2pt(xa, xb, R_ba, thr, seed=seed),
                   "1pt (IMU, planar)": ransac_1pt(xa, xb, R_ba, thr, plane_normal=up, seed=seed),
                   "5pt (OpenCV)": ransac_5pt(xa, xb, thr), "8pt (OpenCV)": ransac_8pt(xa, xb, thr)}
        for name, res in results.items():
            counts[name] += [np.sum(res.inliers & inlier), np.sum(res.inliers & outlier), np.sum(inlier)]
    return {name: {"precision": float(c[0] / max(c[0] + c[1], 1)), "recall": float(c[0] / max(c[2], 1))}
            for name, c in counts.items()}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=30.0, help="rendered seconds per path (default 30)")
    ap.add_argument("--work", default="/tmp/vinkit_render", help="folder for the rendered sequences")
    ap.add_argument("--pairs", type=int, default=100, help="frame pairs of the RANSAC study")
    ap.add_argument("--gap", type=int, default=2, help="frames between the two views (default 2 = 0.1 s)")
    ap.add_argument("--outlier-rate", type=float, default=0.2, help="wrong associations added (default 0.2)")
    ap.add_argument("--json", help="write every figure here")
    args = ap.parse_args()
    limit_threads(1)
    work = Path(args.work)
    report = {}
    for path, t_offset in PATHS.items():
        folder = rendered(path, t_offset, args.duration, work)
        seq = load_rendered(folder)
        ds = load_euroc(folder, load_ground_truth=False)
        run = track_euroc(ds, use_imu=True)
        score = score_tracks(seq, run.tracks)
        s = score.summary()
        s["front_end_ms_median"] = float(np.median([f.ms for f in run.frames]))
        ages = _age_table(score, run.tracks)
        rs = ransac_study(seq, folder, run.tracks, args.pairs, args.gap, args.outlier_rate)
        report[path] = {"tracks": s, "by_age": ages, "ransac": rs}
        print(f"{path} ({args.duration:g} s from {t_offset:g} s, 20 Hz stereo):")
        print(f"   temporal median {s['temporal_median_px']:.3f} px (p95 {s['temporal_p95_px']:.2f}), stereo median "
              f"{s['stereo_median_px']:.3f} px (p95 {s['stereo_p95_px']:.2f}), outlier tracks "
              f"{100 * s['outlier_track_fraction']:.2f} % of {s['tracks']}, median track length "
              f"{s['median_track_length']:.0f} frames, front end {s['front_end_ms_median']:.1f} ms/frame")
        for r in ages:
            print(f"   age {r['age_frames']:>6} frames: {r['n']:6d} obs, median {r['median_px']:.3f} px, "
                  f"> 2 px {100 * r['over_2px']:.2f} %")
        for name, r in rs.items():
            print(f"   {name:18s} precision {r['precision']:.4f}  recall {r['recall']:.4f}")
    start = shared_dir() / "data" / "euroc_v101_start" if shared_dir() else None
    if start is not None and start.is_dir():
        real = track_euroc(load_euroc(start, load_ground_truth=False), use_imu=True)
        report["real_static_ms_median"] = float(np.median([f.ms for f in real.frames]))
        print(f"front end on the real static EuRoC frames: {report['real_static_ms_median']:.1f} ms/frame")
    if args.json:
        Path(args.json).write_text(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
