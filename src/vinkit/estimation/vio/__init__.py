"""Tightly-coupled sliding-window VIO (CPI paper Sec. 3.1–3.2, 5.1, 7.1, App. B–C).

Public API::

    from vinkit.estimation.vio import VioConfig, load_input, run_vio
    inp = load_input("path/to/euroc_folder_or_tracks.csv", mono=False)
    res = run_vio(inp, VioConfig(model="cpi2"), init="auto")   # auto | static | dynamic | given
    res.trajectory()        # PoseTrajectory (absolute s, R_WB, p_WB) -> datasets.write_tum
    res.summary()           # frames, real-time factor (wall, CPU), time split, init report

    vio = SlidingWindowVio(ext, imu_t, gyro, accel, noise, focal, config)   # frame by frame
    vio.initialize(t, t_ns, cams, ids, xy, NavState(...)); vio.add_frame(t, t_ns, cams, ids, xy)

Modules: :mod:`.window` (``NavState`` and the window store: states, landmarks, observations,
IMU measurements, dense prior), :mod:`.factors` (inverse-depth track kernel and its GTSAM
wrappers), :mod:`.imu_adapter` (bridge to ``vinkit.imu``), :mod:`.solver` (the native window
optimizer: compiled track and IMU kernels, landmarks eliminated analytically),
:mod:`.marginalization` (dense Schur complement into the prior; GTSAM reference),
:mod:`.reference` (the same window as a GTSAM graph, ``VioConfig(solver="gtsam")``),
:mod:`.estimator` (the window logic), :mod:`.initialization` (static / closed-form),
:mod:`.pipeline` (inputs, frame loop), :mod:`.config`.
"""

from vinkit.estimation.vio.config import VioConfig
from vinkit.estimation.vio.estimator import FrameEstimate, SlidingWindowVio
from vinkit.estimation.vio.pipeline import VioInput, VioResult, load_input, run_vio
from vinkit.estimation.vio.window import NavState

__all__ = [
    "FrameEstimate",
    "NavState",
    "SlidingWindowVio",
    "VioConfig",
    "VioInput",
    "VioResult",
    "load_input",
    "run_vio",
]
