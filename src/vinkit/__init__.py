"""vinkit: a toolkit for visual-inertial navigation.

Public entry points (each also a ``vinkit`` command; see the README):

* ``preintegrate`` (:mod:`vinkit.imu`): CPI Model 1/2 and discrete preintegration, covariances,
  bias and orientation Jacobians;
* ``ClosedFormSolver`` (:mod:`vinkit.init`) and ``track_window`` (:mod:`vinkit.init.windows`):
  Martinelli's closed-form visual-inertial structure from motion on a window of tracks;
* ``analyze`` and ``load_system`` (:mod:`vinkit.observability`): the rank criterion, continuous
  symmetries and unknown inputs of a control-affine system;
* ``run_vio``, ``load_input`` and ``VioConfig`` (:mod:`vinkit.estimation.vio`): the sliding-window
  VIO from an EuRoC folder, a ROS bag or a tracks CSV;
* ``simulate_dataset`` / ``SimConfig`` (:mod:`vinkit.sim`) and ``render_dataset`` /
  ``RenderConfig`` (:mod:`vinkit.render.sequence`): simulated and rendered recordings with truth;
* ``load_euroc`` (:mod:`vinkit.datasets`), ``open_recording`` / ``RecordingOptions`` (an EuRoC
  folder or a ROS1/ROS2 bag with a Kalibr calibration, :mod:`vinkit.datasets.recording`),
  ``ate`` and ``rpe_segments`` (:mod:`vinkit.eval`).

They are loaded on first use (``import vinkit`` stays fast).
"""

from __future__ import annotations

import importlib
from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("vinkit")
except PackageNotFoundError:  # a source tree that is not installed
    __version__ = "0+unknown"

_LAZY = {
    "preintegrate": "vinkit.imu",
    "ClosedFormSolver": "vinkit.init",
    "track_window": "vinkit.init.windows",
    "analyze": "vinkit.observability",
    "load_system": "vinkit.observability",
    "run_vio": "vinkit.estimation.vio",
    "load_input": "vinkit.estimation.vio",
    "VioConfig": "vinkit.estimation.vio",
    "simulate_dataset": "vinkit.sim",
    "SimConfig": "vinkit.sim",
    "render_dataset": "vinkit.render.sequence",
    "RenderConfig": "vinkit.render.sequence",
    "load_euroc": "vinkit.datasets",
    "open_recording": "vinkit.datasets.recording",
    "RecordingOptions": "vinkit.datasets.recording",
    "ate": "vinkit.eval",
    "rpe_segments": "vinkit.eval",
}

__all__ = ["__version__", *_LAZY]


def __getattr__(name: str):
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'vinkit' has no attribute {name!r}")
