"""``vinkit render``: a rendered stereo image sequence with IMU and exact ground truth (EuRoC layout)."""

from __future__ import annotations

import argparse

#: CLI option -> RenderConfig field.
_FIELDS = ("trajectory", "duration", "t_offset", "cam_rate", "imu_rate", "noise", "scene", "texture_dir",
           "cameras", "stereo", "sensor_noise", "exposure_noise", "blur", "exposure_s", "calib_error",
           "seed")


def register(sub: argparse._SubParsersAction) -> None:
    from vinkit.cli.simulate import calib_error_help

    p = sub.add_parser(
        "render", help="render stereo images + IMU + ground truth along a trajectory (EuRoC layout)",
        description="Render a textured scene (a room, corridor or boxes sized to the path, or a scene "
        "YAML) with the real EuRoC VI-Sensor calibration (752x480, radial-tangential distortion, the "
        "real T_BS) or a fisheye rig (equidistant 512x512, --cameras fisheye) along a trajectory, and write DIR/mav0/cam0|cam1 PNGs, imu0 (the simulator's IMU, "
        "the same samples as 'vinkit simulate' with the same settings), the ground truth, scene.yaml "
        "and render.yaml. 'vinkit track' and 'vinkit run' read the result like a real recording.")
    p.add_argument("--trajectory", default="euroc_V1_01_easy",
                   help="a TUM-like pose file or a shared trajectory's name (euroc_V1_01_easy, udel_gore, "
                   "tum_corridor1_512_16_okvis, udel_arl_short); default euroc_V1_01_easy")
    p.add_argument("--duration", type=float, default=30.0, help="rendered time [s] (default 30)")
    p.add_argument("--t-offset", type=float, default=0.0, help="skip this much of the trajectory [s]")
    p.add_argument("--cam-rate", type=float, default=20.0, help="camera rate [Hz] (default 20)")
    p.add_argument("--imu-rate", type=float, default=200.0, help="IMU rate [Hz] (default 200)")
    p.add_argument("--noise", default="euroc", help="IMU noise preset: euroc (default), xsens or none")
    p.add_argument("--scene", default="room", help="room (default), corridor, boxes or a scene YAML file")
    p.add_argument("--texture-dir", help="texture the scene with the images of this folder")
    p.add_argument("--cameras", default="euroc", choices=["euroc", "fisheye"],
                   help="camera rig: euroc (VI-Sensor cam0/cam1, default) or fisheye (equidistant 512x512, "
                   "105 deg across / 150 deg diagonal field of view, on the VI-Sensor's extrinsics)")
    p.add_argument("--stereo", action=argparse.BooleanOptionalAction, default=True,
                   help="cam0 + cam1 (default) or cam0 only (--no-stereo)")
    p.add_argument("--sensor-noise", type=float, default=1.8,
                   help="white image noise std [DN] (default 1.8, as measured on the real EuRoC frames)")
    p.add_argument("--exposure-noise", action="store_true", help="random exposure gain changes between frames")
    p.add_argument("--blur", action="store_true", help="motion blur from the true motion during the exposure")
    p.add_argument("--exposure-s", type=float, default=0.005, help="exposure time for --blur [s] (default 0.005)")
    p.add_argument("--seed", type=int, default=0, help="root random seed (default 0)")
    p.add_argument("--calib-error", metavar="SPEC", help=calib_error_help())
    p.add_argument("--depth", action="store_true",
                   help="also write depth maps: mav0/camN/depth/<t_ns>.png, uint16 millimetres (0: none)")
    p.add_argument("--landmarks-out", help="CSV of the true projections of the scene's corners in every frame")
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--json", action="store_true", help="print a JSON summary")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import time

    from tqdm import tqdm

    from vinkit.cli._common import emit_json
    from vinkit.render.sequence import RenderConfig, render_dataset

    config = RenderConfig(**{f: getattr(args, f) for f in _FIELDS})
    start = time.perf_counter()
    bar = tqdm(desc="render", unit="frame", disable=args.json or None)

    def on_frame(k: int, total: int) -> None:
        bar.total = total
        bar.update(1)

    try:
        summary = render_dataset(config, args.out, args.landmarks_out, on_frame, depth=args.depth)
    finally:
        bar.close()
    summary["wall_s"] = time.perf_counter() - start
    summary["out"] = args.out
    if args.json:
        emit_json(summary)
    else:
        pairs = summary["frames"] / max(summary["render_s"], 1e-9)
        print(f"rendered {summary['frames']} frames x {summary['cameras']} cameras "
              f"({summary['t_end'] - summary['t_start']:.2f} s, {summary['quads']} rectangles) in "
              f"{summary['wall_s']:.1f} s ({pairs:.1f} frames/s rendering, PNGs written alongside) "
              f"-> {args.out}")
    return 0
