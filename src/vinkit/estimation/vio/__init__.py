"""Tightly-coupled sliding-window VIO on GTSAM (CPI paper Sec. 3.1–3.2, 5.1, 7.1, App. B–C).

Public API::

    from vinkit.estimation.vio import VioConfig, load_input, run_vio
    inp = load_input("path/to/euroc_folder_or_tracks.csv", mono=False)
    res = run_vio(inp, VioConfig(model="cpi2"), init="auto")   # auto | static | dynamic | given
    res.trajectory()        # PoseTrajectory (absolute s, R_WB, p_WB) -> datasets.write_tum
    res.summary()           # frames, real-time factor (wall, CPU), time split, init report

    vio = SlidingWindowVio(ext, imu_t, gyro, accel, noise, focal, config)   # frame by frame
    vio.initialize(t, t_ns, cams, ids, xy, NavState(...)); vio.add_frame(t, t_ns, cams, ids, xy)

Modules: :mod:`.factors` (inverse-depth track factor, IMU factor wrapper), :mod:`.imu_adapter`
(bridge to ``vinkit.imu``), :mod:`.marginalization` (Schur complement into a linear prior),
:mod:`.solver` (the window optimizer: landmarks eliminated analytically; ``VioConfig(solver="gtsam")``
selects GTSAM's Levenberg–Marquardt instead), :mod:`.estimator` (the window), :mod:`.initialization` (static / closed-form), :mod:`.pipeline`
(inputs, frame loop), :mod:`.config`.
"""

from vinkit.estimation.vio.config import VioConfig
from vinkit.estimation.vio.estimator import FrameEstimate, NavState, SlidingWindowVio
from vinkit.estimation.vio.pipeline import VioInput, VioResult, load_input, run_vio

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
