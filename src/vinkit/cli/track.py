"""``vinkit track DATASET``: stereo KLT tracks (features.csv), per-frame summary, visualization."""

from __future__ import annotations

import argparse

from vinkit.cli._inputs import add_recording_arguments


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "track", help="track features through an EuRoC recording (stereo KLT + IMU-aided RANSAC)",
        description="Run the visual front end (FAST on a grid, KLT temporal and left-to-right "
        "stereo tracking with forward-backward and epipolar checks, gyro-aided 2-point RANSAC) on "
        "an EuRoC-layout folder. Writes features.csv rows (timestamp_ns,cam_id,feature_id,u,v,"
        "x_norm,y_norm; a stereo match has the same feature_id in cam 0 and cam 1).")
    p.add_argument("dataset", help="EuRoC folder (containing mav0/ or imu0/) or ROS bag (with --calib)")
    add_recording_arguments(p)
    p.add_argument("--start", default="0", help="start [s]: after the first cam0 frame, or absolute (as in the "
                   "CSV / 1e9) when at least its timestamp (default 0)")
    p.add_argument("--duration", type=float, default=None, help="length [s] (default: to the end)")
    p.add_argument("--out", default=None, help="write the tracks to this features.csv")
    p.add_argument("--png", default=None, metavar="DIR", help="write one picture per frame here")
    p.add_argument("--video", default=None, metavar="OUT.mp4", help="write the pictures as a video")
    p.add_argument("--features", type=int, default=200, help="target live tracks (default 200)")
    p.add_argument("--equalize", action="store_true", help="CLAHE-equalize the images first")
    p.add_argument("--no-imu", action="store_true",
                   help="ignore the gyroscope (8-point RANSAC instead of IMU-aided 2-point)")
    p.add_argument("--json", action="store_true", help="print JSON (frames and summary)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from pathlib import Path

    import cv2

    from vinkit.cli._common import emit_json, parse_time
    from vinkit.cli._inputs import recording_options
    from vinkit.datasets import write_features_csv
    from vinkit.datasets.recording import open_recording
    from vinkit.errors import VinkitError
    from vinkit.vision.frontend import draw_tracks, track_euroc
    from vinkit.vision.tracker import TrackerConfig

    if args.duration is not None and args.duration <= 0:
        raise VinkitError(f"--duration must be > 0 s, got {args.duration}")
    if args.features < 1:
        raise VinkitError(f"--features must be >= 1, got {args.features}")
    ds = open_recording(args.dataset, recording_options(args), load_features=False)
    if not ds.cameras or not len(ds.cameras[0]):
        raise VinkitError("no cam0 frames to track", source=args.dataset)
    start_s, start_abs = parse_time(args.start, int(ds.cameras[0].t_ns[0]), "--start")
    png_dir = Path(args.png) if args.png else None
    if png_dir is not None:
        png_dir.mkdir(parents=True, exist_ok=True)
    writer: list[cv2.VideoWriter] = []
    bar = _Progress(args.quiet or args.json)

    def on_frame(i, img0, img1, tracker, stats):
        bar.update(stats)
        if png_dir is None and args.video is None:
            return
        # Rows of this frame only; trails come from the recent rows of the tracker's history.
        vis = draw_tracks(img0, img1, tracker.tracks(), stats.timestamp_ns)
        if png_dir is not None:
            cv2.imwrite(str(png_dir / f"{stats.timestamp_ns}.png"), vis)
        if args.video is not None:
            if not writer:
                h, w = vis.shape[:2]
                vw = cv2.VideoWriter(args.video, cv2.VideoWriter_fourcc(*"mp4v"), 20.0, (w, h))
                if not vw.isOpened():
                    raise VinkitError("cannot open a video writer (mp4v) for this path", args.video)
                writer.append(vw)
            writer[0].write(vis)

    config = TrackerConfig(n_features=args.features, equalize=args.equalize)
    try:
        result = track_euroc(ds, start_s, args.duration, config, not args.no_imu, on_frame)
    finally:
        bar.close()
        for vw in writer:
            vw.release()
    if args.out:
        write_features_csv(args.out, result.tracks)
    summary = result.summary()
    frames = [{"timestamp_ns": f.timestamp_ns, "n_tracks": f.n_tracks, "n_new": f.n_new,
               "n_lost": f.n_lost, "n_stereo": f.n_stereo, "inlier_ratio": f.inlier_ratio,
               "ransac": f.ransac_method, "ms": f.ms} for f in result.frames]
    if args.json:
        emit_json({"dataset": str(ds.root), "start_s": start_s, "start_abs": str(start_abs), "frames": frames,
                   "summary": summary, "warnings": ds.warnings + result.warnings, "out": args.out})
        return 0
    for w in ds.warnings + result.warnings:
        print(f"warning: {w}")
    print(f"frames               {summary['n_frames']}")
    print(f"features (ids)       {summary['n_features']}")
    print(f"tracks per frame     median {summary['median_tracks']:.0f}, min {summary['min_tracks']}")
    print(f"stereo per frame     median {summary['median_stereo']:.0f}")
    print(f"track length         median {summary['median_track_length']:.0f} frames")
    print(f"stereo epipolar      median {summary['epipolar_median_px']:.3f} px, "
          f"p95 {summary['epipolar_p95_px']:.3f} px")
    print(f"time                 median {summary['median_ms']:.1f} ms per frame")
    print(f"gyro bias            {summary['gyro_bias']}")
    if args.out:
        print(f"wrote                {args.out}")
    return 0


class _Progress:
    """tqdm bar on stderr showing live tracks and stereo matches (hidden when quiet)."""

    def __init__(self, quiet: bool):
        from tqdm import tqdm

        self._bar = tqdm(desc="track", unit="frame", disable=quiet or None)

    def update(self, stats) -> None:
        self._bar.set_postfix(tracks=stats.n_tracks, stereo=stats.n_stereo, refresh=False)
        self._bar.update(1)

    def close(self) -> None:
        self._bar.close()
