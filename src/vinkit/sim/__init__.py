"""Simulator: trajectories with exact derivatives, IMU and feature simulation, datasets, Monte Carlo.

Public API::

    traj = SplineTrajectory.from_file(path) | RandomMotionTrajectory.icra(...) | circle(...) | ...
    st = traj.state(t)                     # TrajectoryState: R_WB, p_W, v_W, a_W, omega_B, omega_dot_B
    imu, bg, ba = simulate_imu(traj, rate_hz, noise, ...)
    tracks, landmarks = simulate_features(traj, cam_times, calibs, landmarks, ...)
    data = simulate_dataset(SimConfig(...), out_dir)   # EuRoC layout + features.csv + sim.yaml

The Monte Carlo engine is :mod:`vinkit.sim.montecarlo` (``run_trials``).
"""

from vinkit.sim.analytic import (
    AnalyticTrajectory,
    circle,
    constant_acceleration,
    constant_velocity,
    figure_eight,
)
from vinkit.sim.camera import camera_poses, project, simulate_features, undistort, visible
from vinkit.sim.dataset import (
    SimConfig,
    SimulatedDataset,
    make_trajectory,
    simulate_dataset,
    write_dataset,
)
from vinkit.sim.imu import allan_deviation, simulate_imu
from vinkit.sim.landmarks import BoxLandmarks, FrustumLandmarks, WallLandmarks
from vinkit.sim.random_motion import RandomMotionTrajectory
from vinkit.sim.trajectory import SplineTrajectory, Trajectory, TrajectoryState

__all__ = [
    "AnalyticTrajectory",
    "BoxLandmarks",
    "FrustumLandmarks",
    "RandomMotionTrajectory",
    "SimConfig",
    "SimulatedDataset",
    "SplineTrajectory",
    "Trajectory",
    "TrajectoryState",
    "WallLandmarks",
    "allan_deviation",
    "camera_poses",
    "circle",
    "constant_acceleration",
    "constant_velocity",
    "figure_eight",
    "make_trajectory",
    "project",
    "simulate_features",
    "simulate_dataset",
    "simulate_imu",
    "undistort",
    "visible",
    "write_dataset",
]
