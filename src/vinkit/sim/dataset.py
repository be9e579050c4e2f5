"""Whole simulated recordings: one :class:`SimConfig` -> trajectory, IMU, ground truth, feature tracks.

Written in the EuRoC ASL layout that :func:`vinkit.datasets.load_euroc` reads::

    DIR/mav0/imu0/data.csv, imu0/sensor.yaml        IMU samples and the (nominal) noise densities
    DIR/mav0/state_groundtruth_estimate0/data.csv   true pose, velocity and biases at every IMU sample
    DIR/mav0/cam0|cam1/sensor.yaml, data.csv        nominal calibration; frame times (no image files)
    DIR/mav0/features.csv                           timestamp_ns,cam_id,feature_id,u,v,x_norm,y_norm
    DIR/mav0/landmarks.csv                          feature_id,x,y,z: true world point of each track [m]
    DIR/sim.yaml                                    every SimConfig field (seed included) + what was made
    DIR/mav0/calib_truth.yaml, camchain_truth.yaml  with ``calib_error``: the true calibration and the error

With ``calib_error`` the data are generated with the true calibration and the files report a
perturbed one (:mod:`vinkit.sim.calib_error`: ``sensor.yaml``, and camera and feature times
``t_written = t_true - td``).

``SimConfig.from_yaml(DIR / "sim.yaml")`` reproduces a run bit for bit. Random streams for the
trajectory, the IMU and the features are independent children of ``seed`` (``numpy.random.SeedSequence``),
so changing e.g. the pixel noise leaves the IMU samples unchanged.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from vinkit.datasets import (
    FeatureTracks,
    GroundTruth,
    ImuData,
    s_to_ns,
    write_camera_yaml,
    write_features_csv,
    write_groundtruth_csv,
    write_imu_csv,
    write_imu_yaml,
    write_landmarks_csv,
)
from vinkit.datasets.shared import shared_dir
from vinkit.datasets.yamlfile import load_yaml_mapping
from vinkit.errors import VinkitError
from vinkit.geometry import GRAVITY
from vinkit.geometry.so3 import Array
from vinkit.sensors import ZERO_IMU_NOISE, CameraCalibration
from vinkit.sim.analytic import circle, constant_acceleration, constant_velocity, figure_eight
from vinkit.sim.calib_error import (
    AppliedCalibError,
    draw_calib_error,
    parse_calib_error,
    write_calib_truth,
)
from vinkit.sim.camera import simulate_features, undistort
from vinkit.sim.imu import simulate_imu
from vinkit.sim.landmarks import LANDMARK_GENERATORS
from vinkit.sim.presets import (
    FNT_EXTRINSIC_ERROR,
    XSENS_MTX_BA,
    XSENS_MTX_BG,
    camera_preset,
    imu_noise_preset,
)
from vinkit.sim.random_motion import RandomMotionTrajectory
from vinkit.sim.trajectory import SplineTrajectory, Trajectory, check_positive

TRAJECTORY_NAMES = ("random-icra", "random-fnt", "circle", "figure-eight", "constant-velocity",
                    "constant-acceleration")


@dataclass
class SimConfig:
    """Every parameter of a simulated recording (units: s, Hz, m, px, deg as named).

    Attributes:
        trajectory: a TUM-like file path or one of :data:`TRAJECTORY_NAMES`.
        duration: simulated time [s]; ``t_offset`` [s] skips the start of a trajectory file;
            ``knot_dt`` [s] is the spline knot spacing for files.
        imu_rate, cam_rate: sample rates [Hz].
        noise: IMU noise preset ``euroc`` | ``xsens`` | ``none``; ``random_walk`` evolves the biases.
        bg0, ba0: initial biases [rad/s], [m/s^2]; None: the preset's (FnT's constant biases for
            ``xsens``, zero otherwise).
        gravity: ``|g|`` [m/s^2].
        cameras: camera rig preset, ``euroc`` (VI-Sensor cam0/cam1) or ``body`` (one distortion-free
            camera at the IMU frame, FnT Sec. 3.3.2); ``stereo`` keeps the rig's second camera.
        n_features: features per frame (None: all visible); ``max_track_length`` [frames];
            ``track_loss_rate``: per-frame probability that a track is lost.
        pixel_noise [px] or ``angular_noise_deg`` [deg]; ``outlier_rate`` in [0, 1].
        landmarks: ``walls`` | ``box`` | ``frustum``; ``n_landmarks``, ``landmark_margin`` [m];
            ``spawn_depth`` [m]: spawn points in view when too few are visible (None: never).
        min_depth, max_depth: visibility limits [m].
        extrinsic_error: simulate the cameras at ``T_BS @ FNT_EXTRINSIC_ERROR`` (FnT Sec. 3.3.2)
            while the written ``sensor.yaml`` keeps the nominal ``T_BS``.
        calib_error: a :func:`~vinkit.sim.calib_error.parse_calib_error` spec
            (``"rot=2deg,trans=3cm,focal=1%,td=8ms"``): simulate with the rig's calibration, write
            one perturbed by it (drawn from ``seed``) and the truth (:mod:`vinkit.sim.calib_error`);
            None: none. Not with ``extrinsic_error``.
        seed: root seed of every random draw.
    """

    trajectory: str = "figure-eight"
    duration: float = 20.0
    t_offset: float = 0.0
    knot_dt: float = 0.1
    imu_rate: float = 200.0
    cam_rate: float = 20.0
    noise: str = "euroc"
    random_walk: bool = True
    bg0: tuple[float, float, float] | None = None
    ba0: tuple[float, float, float] | None = None
    gravity: float = GRAVITY
    cameras: str = "euroc"
    stereo: bool = True
    n_features: int | None = 100
    max_track_length: int | None = None
    track_loss_rate: float = 0.0
    pixel_noise: float | None = 1.0
    angular_noise_deg: float | None = None
    outlier_rate: float = 0.0
    landmarks: str = "walls"
    n_landmarks: int = 3000
    landmark_margin: float = 3.0
    spawn_depth: tuple[float, float] | None = (1.0, 8.0)
    min_depth: float = 0.2
    max_depth: float = 40.0
    extrinsic_error: bool = False
    calib_error: str | None = None
    seed: int = 0

    def __post_init__(self) -> None:
        for name in ("duration", "imu_rate", "cam_rate", "knot_dt", "gravity"):
            check_positive(getattr(self, name), name)
        imu_noise_preset(self.noise)
        camera_preset(self.cameras)
        if self.landmarks not in LANDMARK_GENERATORS:
            raise VinkitError(f"unknown landmark layout {self.landmarks!r}; expected one of "
                              f"{sorted(LANDMARK_GENERATORS)}", source="landmarks")
        if int(self.seed) != self.seed:
            raise VinkitError(f"expected an integer seed, got {self.seed!r}", source="seed")
        if self.calib_error is not None:
            parse_calib_error(self.calib_error, source="calib_error")
            if self.extrinsic_error:
                raise VinkitError("give calib_error or extrinsic_error, not both", source="calib_error")

    def to_dict(self) -> dict:
        """Plain-Python dict of every field (tuples as lists), as written to ``sim.yaml``."""
        return {k: list(v) if isinstance(v, tuple) else v for k, v in dataclasses.asdict(self).items()}

    @classmethod
    def from_dict(cls, data: dict, source: str | Path | None = None) -> SimConfig:
        """Config from a dict (e.g. ``sim.yaml``'s ``config``); unknown keys raise :class:`VinkitError`."""
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(data) - names)
        if unknown:
            raise VinkitError(f"unknown SimConfig fields {unknown}; expected some of {sorted(names)}",
                              source=source)
        return cls(**typed_fields(cls, data, source))

    @classmethod
    def from_yaml(cls, path: str | Path) -> SimConfig:
        """Config recorded in a ``sim.yaml`` written by :func:`simulate_dataset`."""
        return cls.from_dict(config_section(path, "sim.yaml"), source=path)


_TYPES = {"float": (int, float), "int": (int,), "bool": (bool,), "str": (str,), "None": (type(None),)}


def typed_fields(cls, data: dict, source) -> dict:
    """``data``'s values checked against the dataclass ``cls``'s field annotations (``float``,
    ``int``, ``bool``, ``str``, ``tuple[...]`` and ``| None``; lists become tuples), so that a
    value of the wrong kind is a :class:`VinkitError` naming the field, not a crash further on."""
    out = {}
    for f in dataclasses.fields(cls):
        if f.name not in data:
            continue
        value = data[f.name]
        kinds = [k.strip() for k in str(f.type).split("|")]
        ok = False
        for kind in kinds:
            if kind.startswith("tuple"):
                n = kind.count(",") + 1
                if isinstance(value, list | tuple) and len(value) == n and all(
                        isinstance(v, int | float) and not isinstance(v, bool) for v in value):
                    value, ok = tuple(value), True
            elif kind in _TYPES and isinstance(value, _TYPES[kind]) and not (
                    kind in ("float", "int") and isinstance(value, bool)):
                ok = True
        if not ok:
            raise VinkitError(f"field {f.name!r}: expected {f.type}, got {value!r}", source=source)
        out[f.name] = value
    return out


def config_section(path: str | Path, label: str) -> dict:
    """The ``config`` mapping of a recording's summary file (``sim.yaml``, ``render.yaml``)."""
    data = load_yaml_mapping(path, label)
    if not isinstance(data.get("config"), dict):
        raise VinkitError("expected a mapping with a 'config' section", source=path)
    return data["config"]


@dataclass
class SimulatedDataset:
    """Everything one simulation produced (times relative to ``trajectory.t_origin_ns``).

    ``calibs`` and ``tracks`` are what is written (the reported calibration and, with a
    ``calib_error``, camera times ``t_true - td``); ``true_calibs`` made the data.
    """

    config: SimConfig
    trajectory: Trajectory
    imu: ImuData
    ground_truth: GroundTruth
    tracks: FeatureTracks
    landmarks: Array
    outliers: Array
    calibs: list[CameraCalibration]
    true_calibs: list[CameraCalibration] = field(default_factory=list)
    calib_error: AppliedCalibError | None = None


def make_trajectory(config: SimConfig, seed: np.random.SeedSequence | int | None = None) -> Trajectory:
    """The trajectory named by ``config.trajectory`` (a file path or a :data:`TRAJECTORY_NAMES` entry)."""
    name, d = config.trajectory, config.duration
    seed = np.random.default_rng(seed)
    if name == "random-icra":
        return RandomMotionTrajectory.icra(d, seed=seed)
    if name == "random-fnt":
        return RandomMotionTrajectory.fnt(d, seed=seed)
    makers = {"circle": circle, "figure-eight": figure_eight, "constant-velocity": constant_velocity,
              "constant-acceleration": constant_acceleration}
    if name in makers:
        return makers[name](duration=d)
    return SplineTrajectory.from_file(trajectory_file(name), knot_dt=config.knot_dt, duration=d,
                                      t_offset=config.t_offset)


def trajectory_file(name: str) -> Path:
    """The pose file ``name`` names: a path, or a recorded path of the shared data by its name
    (``udel_gore`` or ``udel_gore.txt`` in ``../shared/data/trajectories``)."""
    path = Path(name)
    if path.is_file():
        return path
    shared = shared_dir()
    folder = shared / "data" / "trajectories" if shared is not None else None
    for candidate in ((folder / name, folder / f"{name}.txt") if folder is not None else ()):
        if candidate.is_file():
            return candidate
    known = sorted(f.stem for f in folder.glob("*.txt")) if folder is not None and folder.is_dir() else []
    raise VinkitError(f"neither a file, nor one of {list(TRAJECTORY_NAMES)}, nor a shared trajectory "
                      f"{known}", source=f"trajectory={name}")


def _with_T_BS(calib: CameraCalibration, T_BS: Array) -> CameraCalibration:
    return dataclasses.replace(calib, T_BS=T_BS)


def simulate_motion(config: SimConfig, trajectory: Trajectory | None = None
                    ) -> tuple[Trajectory, ImuData, GroundTruth]:
    """Trajectory, IMU samples and ground truth of ``config`` (``trajectory`` replaces the one it
    names). Draws from children 0 (trajectory) and 1 (IMU) of ``SeedSequence(config.seed)``, so a
    rendered recording (:mod:`vinkit.render`) with the same settings has the very same samples."""
    traj_seed, imu_seed = np.random.SeedSequence(config.seed).spawn(2)
    traj = make_trajectory(config, traj_seed) if trajectory is None else trajectory
    preset_bias = config.noise == "xsens"
    bg0 = config.bg0 if config.bg0 is not None else (XSENS_MTX_BG if preset_bias else np.zeros(3))
    ba0 = config.ba0 if config.ba0 is not None else (XSENS_MTX_BA if preset_bias else np.zeros(3))
    imu, bg, ba = simulate_imu(traj, config.imu_rate, imu_noise_preset(config.noise), bg0, ba0,
                               config.random_walk, config.gravity, np.random.default_rng(imu_seed))
    st = traj.state(imu.t)
    return traj, imu, GroundTruth(imu.t, st.p_W, st.R_WB, st.v_W, bg, ba, traj.t_origin_ns)


def simulate_dataset(config: SimConfig, out_dir: str | Path | None = None,
                     trajectory: Trajectory | None = None) -> SimulatedDataset:
    """Simulate the recording ``config`` describes; write it under ``out_dir`` when given.

    ``trajectory`` replaces ``config.trajectory`` / ``config.duration`` with a ready-made motion
    (e.g. ``RandomMotionTrajectory.icra(v0=...)``); ``sim.yaml`` then records its type and span
    but cannot rebuild it.
    """
    generator_cls = LANDMARK_GENERATORS[config.landmarks]
    traj, imu, gt = simulate_motion(config, trajectory)
    feat_seed = np.random.SeedSequence(config.seed).spawn(3)[2]

    rig = camera_preset(config.cameras)
    calibs = list(rig if config.stereo else rig[:1])
    calibs = [dataclasses.replace(c, rate_hz=float(config.cam_rate)) for c in calibs]
    true_calibs = ([_with_T_BS(c, c.T_BS @ FNT_EXTRINSIC_ERROR) for c in calibs]
                   if config.extrinsic_error else calibs)
    if config.landmarks == "frustum":
        generator = generator_cls(spawn_depth=config.spawn_depth or (1.0, 8.0))
    else:
        generator = generator_cls(n=config.n_landmarks, margin=config.landmark_margin,
                                  spawn_depth=config.spawn_depth)
    cam_times = traj.sample_times(config.cam_rate)
    tracks, landmarks, outliers = simulate_features(
        traj, cam_times, true_calibs, generator, pixel_noise=config.pixel_noise,
        angular_noise_deg=config.angular_noise_deg, n_features=config.n_features,
        max_track_length=config.max_track_length, track_loss_rate=config.track_loss_rate,
        min_depth=config.min_depth,
        max_depth=config.max_depth, outlier_rate=config.outlier_rate,
        seed=np.random.default_rng(feat_seed), return_outliers=True)
    applied = None
    if config.calib_error is not None:
        applied = draw_calib_error(config.calib_error, len(calibs), config.seed)
        calibs = applied.reported(true_calibs)
        tracks = reported_tracks(tracks, calibs, applied)
    data = SimulatedDataset(config, traj, imu, gt, tracks, landmarks, outliers, calibs, true_calibs, applied)
    if out_dir is not None:
        write_dataset(data, out_dir)
    return data


def reported_tracks(tracks: FeatureTracks, calibs: list[CameraCalibration],
                    applied: AppliedCalibError) -> FeatureTracks:
    """``tracks`` (true pixels) as a user of the reported ``calibs`` sees them: times ``t - td``
    and, when the intrinsics are perturbed, normalized coordinates undistorted with ``calibs``."""
    return _retimed(tracks, calibs, -applied.td_ns, applied.error.intrinsic)


def true_tracks(data: SimulatedDataset) -> FeatureTracks:
    """The written tracks as the TRUE calibration gives them (the inverse of
    :func:`reported_tracks`): times ``t_written + td`` and normalized coordinates undistorted with
    the true intrinsics; the written tracks themselves without a ``calib_error``."""
    if data.calib_error is None:
        return data.tracks
    return _retimed(data.tracks, data.true_calibs, data.calib_error.td_ns, data.calib_error.error.intrinsic)


def _retimed(tracks: FeatureTracks, calibs: list[CameraCalibration], shift_ns: int, renormalize: bool) -> FeatureTracks:
    """``tracks`` with ``shift_ns`` added to every time and, with ``renormalize``, their pixels
    undistorted with ``calibs``."""
    xy = tracks.xy
    if renormalize:
        xy = np.array(xy, dtype=float)
        for c, calib in enumerate(calibs):
            sel = tracks.cam_id == c
            xy[sel] = undistort(calib, tracks.uv[sel])
    return dataclasses.replace(tracks, t_ns=tracks.t_ns + np.int64(shift_ns), xy=xy)


def write_inertial(mav0: Path, imu: ImuData, gt: GroundTruth, noise: str, imu_rate: float) -> None:
    """``imu0/`` (samples and the preset's noise densities) and ``state_groundtruth_estimate0/``."""
    for sub in ("imu0", "state_groundtruth_estimate0"):
        (mav0 / sub).mkdir(parents=True, exist_ok=True)
    write_imu_csv(mav0 / "imu0" / "data.csv", imu)
    write_imu_yaml(mav0 / "imu0" / "sensor.yaml", imu_noise_preset(noise) or ZERO_IMU_NOISE, imu_rate,
                   comment=f"vinkit sim ({noise})")
    write_groundtruth_csv(mav0 / "state_groundtruth_estimate0" / "data.csv", gt)


def write_dataset(data: SimulatedDataset, out_dir: str | Path) -> Path:
    """Write ``data`` in the layout of the module docstring; returns ``out_dir / "mav0"``."""
    out = Path(out_dir)
    mav0 = out / "mav0"
    cfg = data.config
    write_inertial(mav0, data.imu, data.ground_truth, cfg.noise, cfg.imu_rate)
    frame_ns = s_to_ns(data.trajectory.sample_times(cfg.cam_rate), data.trajectory.t_origin_ns)
    if data.calib_error is not None:
        frame_ns = frame_ns - np.int64(data.calib_error.td_ns)
        write_calib_truth(mav0, data.true_calibs, data.calib_error)
    for c, calib in enumerate(data.calibs):
        cam = mav0 / f"cam{c}"
        cam.mkdir(parents=True, exist_ok=True)
        write_camera_yaml(cam / "sensor.yaml", calib, comment=f"vinkit sim ({cfg.cameras} camera)")
        # EuRoC lists frames as "timestamp,filename"; a simulation has no image files.
        (cam / "data.csv").write_text("#timestamp [ns],filename\n"
                                      + "".join(f"{t},{t}.png\n" for t in frame_ns))
    write_features_csv(mav0 / "features.csv", data.tracks)
    write_landmarks_csv(mav0 / "landmarks.csv", data.landmarks)
    summary = {
        "config": cfg.to_dict(),
        "trajectory_type": type(data.trajectory).__name__,
        "t_origin_ns": int(data.trajectory.t_origin_ns),
        "t_start": float(data.trajectory.t_start), "t_end": float(data.trajectory.t_end),
        "imu_samples": len(data.imu), "camera_frames": len(frame_ns),
        "observations": len(data.tracks), "features": len(data.landmarks),
        "outliers": int(np.sum(data.outliers)),
        "true_T_BS": [np.asarray(c.T_BS).tolist() for c in data.true_calibs],
    }
    (out / "sim.yaml").write_text(yaml.safe_dump(summary, sort_keys=False))
    return mav0
