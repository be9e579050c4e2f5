"""``vinkit compile``: compile every numba kernel ahead of the first real run (a warm-up at install).

vinkit's hot loops (preintegration of the three models, the VIO's track, IMU-factor and
elimination kernels, triangulation, the renderer's ray casting and texturing) are numba functions with ``cache=True``: compiled on first
use (about a minute of CPU in total) and then loaded from numba's cache in milliseconds (next to
the sources, or the user-wide numba cache when that is read-only). Running this once after
``pip install`` moves that minute out of the first real run, so a fresh install's first
``vinkit demo`` costs what its second does. It exercises the same code paths as a real run on a
tiny simulated recording (no shared data needed).
"""

from __future__ import annotations

import argparse
import contextlib
import time


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "compile", help="compile the numba kernels once (run after installing)",
        description=__doc__.splitlines()[0].split(": ", 1)[1] + " Prints the time each part took.")
    p.add_argument("--json", action="store_true", help="print the timings as JSON")
    p.set_defaults(func=run)


def warm_up() -> dict[str, float]:
    """Run every kernel once on small inputs; returns the wall time [s] of each part."""
    import numpy as np

    from vinkit.errors import VinkitError
    from vinkit.estimation.vio.config import VioConfig
    from vinkit.estimation.vio.pipeline import VioInput, run_vio
    from vinkit.estimation.vio.window import NavState
    from vinkit.imu import MODELS, preintegrate
    from vinkit.sensors import EUROC_IMU_NOISE
    from vinkit.sim import SimConfig, simulate_dataset

    times: dict[str, float] = {}
    t = np.arange(0.0, 0.5, 0.005)
    gyro = np.tile([0.1, -0.2, 0.3], (len(t), 1))
    accel = np.tile([0.2, 0.1, 9.8], (len(t), 1))
    for model in MODELS:
        tic = time.perf_counter()
        preintegrate(t, gyro, accel, 0.0012, 0.4, model)
        times[f"preintegration_{model}"] = time.perf_counter() - tic
    tic = time.perf_counter()
    data = simulate_dataset(SimConfig(trajectory="figure-eight", duration=3.0, n_features=40, seed=0))
    inp = VioInput(data.imu, EUROC_IMU_NOISE, data.tracks, data.calibs, data.trajectory.t_origin_ns, "warm-up")
    gt = data.ground_truth
    s0 = NavState(gt.R[0], gt.p[0], gt.v[0], gt.bg[0], gt.ba[0])
    times["simulation"] = time.perf_counter() - tic
    for model in MODELS:
        tic = time.perf_counter()
        run_vio(inp, VioConfig(model=model, inertial_window=3, pose_window=3), init="given", initial_state=s0)
        times[f"vio_{model}"] = time.perf_counter() - tic
    tic = time.perf_counter()
    with contextlib.suppress(VinkitError):  # compiled whether or not this recording initializes
        run_vio(inp, VioConfig(), init="dynamic")
    times["closed_form_init"] = time.perf_counter() - tic
    tic = time.perf_counter()
    _warm_renderer(data.trajectory.state(0.0))
    times["renderer"] = time.perf_counter() - tic
    return times


def _warm_renderer(state) -> None:
    """Render one tiny image (its kernels) in a room around a pose."""
    import numpy as np

    from vinkit.render import Renderer, TextureAtlas, make_scene, procedural_texture
    from vinkit.render.raster import expose
    from vinkit.sim.presets import EUROC_CAM0

    p = state.p_W[0]
    scene = make_scene("boxes", np.array([p - 1.0, p + 1.0]), n_textures=1)
    renderer = Renderer(scene, TextureAtlas.build([procedural_texture(np.random.default_rng(0), 64)]), [EUROC_CAM0])
    L = renderer.render(0, *renderer.camera_pose(0, state.R_WB[0], p))
    renderer.world_points(0, *renderer.camera_pose(0, state.R_WB[0], p), np.array([[10.0, 10.0]]))
    expose(L, 20.0, 200.0, L, 1.0, np.empty(L.shape, np.uint8))


def run(args: argparse.Namespace) -> int:
    from vinkit.cli._common import emit_json

    tic = time.perf_counter()
    times = warm_up()
    total = time.perf_counter() - tic
    if args.json:
        emit_json({"seconds": times, "total_s": total})
        return 0
    for name, sec in times.items():
        print(f"{name:>26}: {sec:6.2f} s")
    print(f"{'total':>26}: {total:6.2f} s (later runs load the compiled kernels from numba's cache)")
    return 0
