"""EuRoC MAV / ASL folder layout: reader and writers.

Layout (``DIR/mav0/`` or ``DIR`` itself when it contains the sensor folders)::

    imu0/data.csv                      timestamp [ns], w_RS_S (3) [rad/s], a_RS_S (3) [m/s^2]
    imu0/sensor.yaml                   Kalibr noise densities, T_BS, rate_hz
    cam0|cam1/data.csv                 timestamp [ns], filename  (images in data/, loaded lazily)
    cam0|cam1/sensor.yaml              T_BS, resolution, intrinsics, distortion
    state_groundtruth_estimate0/data.csv   timestamp, p_RS_R (3), q_RS (w x y z), v_RS_R (3), b_w (3), b_a (3)
    features.csv                       vinkit/simulator feature tracks (optional)

EuRoC's ``q_RS`` is a Hamilton quaternion (w first) giving ``R_WB`` (``../shared/CONVENTIONS.md``).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from vinkit.datasets.features import read_features_csv
from vinkit.datasets.table import parse_int64, read_numeric_table
from vinkit.datasets.types import FeatureTracks, GroundTruth, ImuData, ns_to_s, s_to_ns
from vinkit.errors import VinkitError
from vinkit.geometry.quaternion import quat_to_rot, rot_to_quat
from vinkit.geometry.so3 import Array, is_rotation
from vinkit.sensors import CameraCalibration, ImuNoise

_IMU_WHAT = "timestamp [ns] + 3 gyro [rad/s] + 3 accel [m/s^2]"
_GT_WHAT = "timestamp [ns], p (3), q_wxyz (4), v (3), b_w (3), b_a (3)"
_DIST_LEN = {"radial-tangential": (4, 5), "equidistant": (4, 4), "none": (0, 0)}


def read_imu_csv(path: str | Path, t_origin_ns: int | None = None) -> ImuData:
    """Read EuRoC ``imu0/data.csv``; time origin = first sample unless ``t_origin_ns`` is given."""
    table = read_numeric_table(path, 7, _IMU_WHAT, int_first_column=True)
    table.check_increasing("IMU timestamp")
    origin = int(table.first[0]) if t_origin_ns is None else int(t_origin_ns)
    return ImuData(
        ns_to_s(table.first, origin), table.values[:, 0:3].copy(), table.values[:, 3:6].copy(), origin
    )


def read_groundtruth_csv(path: str | Path, t_origin_ns: int) -> GroundTruth:
    """Read EuRoC ``state_groundtruth_estimate0/data.csv`` (8 columns without v/biases allowed)."""
    table = read_numeric_table(path, (8, 17), _GT_WHAT, int_first_column=True)
    table.check_increasing("ground-truth timestamp")
    vals = table.values
    n = len(vals)
    R = np.stack([quat_to_rot(q) for q in vals[:, 3:7]])
    extra = np.full((n, 9), np.nan)
    extra[:, : vals.shape[1] - 7] = vals[:, 7:]
    return GroundTruth(
        ns_to_s(table.first, t_origin_ns), vals[:, 0:3].copy(), R,
        extra[:, 0:3], extra[:, 3:6], extra[:, 6:9], t_origin_ns,
    )


def read_sensor_yaml(path: str | Path) -> dict:
    """Parse a Kalibr/EuRoC ``sensor.yaml`` (tolerating OpenCV's ``%YAML:1.0`` first line)."""
    path = Path(path)
    if not path.is_file():
        raise VinkitError("sensor.yaml not found", source=path)
    text = path.read_text(encoding="utf-8", errors="replace")
    lines = [ln for ln in text.splitlines() if not ln.startswith("%YAML")]
    try:
        data = yaml.safe_load("\n".join(lines))
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        line = None if mark is None else mark.line + 1 + (len(text.splitlines()) - len(lines))
        raise VinkitError(f"malformed YAML: {getattr(exc, 'problem', exc)}", path, line) from None
    if not isinstance(data, dict):
        raise VinkitError("expected a YAML mapping of sensor fields", source=path)
    return data


def _field(data: dict, key: str, path: Path, expected: str):
    if key not in data:
        raise VinkitError(f"missing field '{key}' (expected {expected})", source=path)
    return data[key]


def _numbers(value, n: int | tuple[int, int], key: str, path: Path) -> list[float]:
    lo, hi = (n, n) if isinstance(n, int) else n
    try:
        out = [float(v) for v in value]
    except (TypeError, ValueError):
        raise VinkitError(f"field '{key}' must be a list of numbers, got {value!r}", path) from None
    if not lo <= len(out) <= hi or not np.all(np.isfinite(out)):
        want = f"{lo}" if lo == hi else f"{lo}-{hi}"
        raise VinkitError(f"field '{key}' must hold {want} finite numbers, got {value!r}", path)
    return out


def _optional_number(data: dict, key: str, default: float, path: Path) -> float:
    """``data[key]`` as a finite number, ``default`` when absent."""
    return _numbers([data[key]], 1, key, path)[0] if key in data else default


def parse_T_BS(data: dict, path: Path) -> Array:
    """The ``T_BS`` 4x4 pose of a sensor.yaml (``{rows, cols, data}``), validated as a rigid transform."""
    node = _field(data, "T_BS", path, "a 4x4 matrix {rows: 4, cols: 4, data: [16 numbers]}")
    raw = node.get("data") if isinstance(node, dict) else node
    T = np.asarray(_numbers(raw, 16, "T_BS.data", path)).reshape(4, 4)
    if not is_rotation(T[:3, :3], tol=1e-4) or not np.allclose(T[3], [0, 0, 0, 1]):
        raise VinkitError("T_BS is not a rigid transform (rotation block not orthonormal)", path)
    return T


def read_camera_yaml(path: str | Path) -> CameraCalibration:
    """Camera calibration from an EuRoC/Kalibr camera ``sensor.yaml``."""
    path = Path(path)
    data = read_sensor_yaml(path)
    model = _field(data, "camera_model", path, "'pinhole'")
    if model != "pinhole":
        raise VinkitError(f"camera_model {model!r} not supported (expected 'pinhole')", path)
    dist_model = _field(data, "distortion_model", path, "radial-tangential | equidistant | none")
    if dist_model not in _DIST_LEN:
        raise VinkitError(
            f"distortion_model {dist_model!r} not supported (expected one of {sorted(_DIST_LEN)})", path
        )
    intr = _numbers(_field(data, "intrinsics", path, "[fu, fv, cu, cv]"), 4, "intrinsics", path)
    dist = _numbers(data.get("distortion_coefficients", []), _DIST_LEN[dist_model],
                    "distortion_coefficients", path)
    res = _numbers(_field(data, "resolution", path, "[width, height]"), 2, "resolution", path)
    return CameraCalibration(
        intrinsics=tuple(intr), distortion_model=dist_model, distortion=tuple(dist),
        resolution=(int(res[0]), int(res[1])), T_BS=parse_T_BS(data, path),
        rate_hz=_optional_number(data, "rate_hz", 20.0, path),
    )


def read_imu_yaml(path: str | Path) -> tuple[ImuNoise, float]:
    """IMU noise densities and ``rate_hz`` from an EuRoC/Kalibr IMU ``sensor.yaml``."""
    path = Path(path)
    data = read_sensor_yaml(path)
    keys = ("gyroscope_noise_density", "accelerometer_noise_density",
            "gyroscope_random_walk", "accelerometer_random_walk")
    vals = [_numbers([_field(data, k, path, "a noise density")], 1, k, path)[0] for k in keys]
    if min(vals) < 0:
        raise VinkitError(f"noise densities must be >= 0, got {dict(zip(keys, vals, strict=True))}", path)
    return ImuNoise(*vals), _optional_number(data, "rate_hz", 200.0, path)


@dataclass
class CameraStream:
    """One camera of an EuRoC folder: calibration, frame times, lazily loaded images."""

    name: str
    folder: Path
    calib: CameraCalibration | None  # None only from ``load_euroc(require_calibration=False)``
    t_ns: np.ndarray
    t: Array
    filenames: list[str]

    def __len__(self) -> int:
        return len(self.t_ns)

    def image_path(self, k: int) -> Path:
        """Path of frame ``k``'s image file."""
        return self.folder / "data" / self.filenames[k]

    def image(self, k: int) -> np.ndarray:
        """Frame ``k`` as a grayscale uint8 array; checks readability and the calibrated resolution."""
        import cv2

        path = self.image_path(k)
        # Checked first so OpenCV does not print its own warning for an absent file.
        img = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE) if path.is_file() else None
        if img is None:
            raise VinkitError("image missing or unreadable (expected a PNG listed in data.csv)", path)
        if self.calib is None:
            return img
        w, h = self.calib.resolution
        if img.shape != (h, w):
            raise VinkitError(
                f"image is {img.shape[1]}x{img.shape[0]} but sensor.yaml resolution is {w}x{h}", path
            )
        return img


def read_camera_csv(
    folder: Path, missing_images: str = "trim", warnings: list[str] | None = None
) -> tuple[np.ndarray, list[str]]:
    """Timestamps [ns] and image filenames of ``camN/data.csv``, checking that each image exists.

    ``missing_images``: ``"error"`` raises for any listed image without a file; ``"trim"`` (default)
    drops absent images at the *end* of the list (a truncated copy of a recording) and appends a
    warning to ``warnings``, but still raises for an image absent in the middle. A stream without
    any image file (simulated, feature-only) keeps its frame times, with a warning.
    """
    path = folder / "data.csv"
    if not path.is_file():
        raise VinkitError("camera data.csv not found", source=path)
    if missing_images not in ("error", "trim"):
        raise VinkitError(f"missing_images must be 'error' or 'trim', got {missing_images!r}")
    t_ns: list[int] = []
    names: list[str] = []
    lines: list[int] = []
    for lineno, raw in enumerate(path.read_text(encoding="utf-8", errors="replace").splitlines(), 1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        fields = [f.strip() for f in line.split(",")]
        if len(fields) != 2:
            raise VinkitError(
                f"expected 2 columns (timestamp [ns], filename), found {len(fields)}", path, lineno
            )
        t_ns.append(parse_int64(fields[0], "timestamp [ns]", path, lineno))
        names.append(fields[1])
        lines.append(lineno)
    _check_increasing(np.asarray(t_ns, dtype=np.int64), path, lines)
    present = [(folder / "data" / name).is_file() for name in names]
    n_keep = len(names)
    if missing_images == "trim" and names and not any(present):
        if warnings is not None:
            warnings.append(f"{folder.name}: no image files (a feature-only or simulated recording); "
                            "frame times kept, images unavailable")
        return np.asarray(t_ns, dtype=np.int64), names
    if missing_images == "trim":
        while n_keep and not present[n_keep - 1]:
            n_keep -= 1
        if n_keep < len(names) and warnings is not None:
            warnings.append(f"{folder.name}: last {len(names) - n_keep} frames listed in {path} "
                            "have no image file (truncated recording); ignored")
    absent = [i for i in range(n_keep) if not present[i]]
    if absent:
        i = absent[0]
        raise VinkitError(f"image {names[i]!r} listed but absent from {folder / 'data'}", path, lines[i])
    return np.asarray(t_ns[:n_keep], dtype=np.int64), names[:n_keep]


def _check_increasing(t_ns: np.ndarray, path: Path, lines: list[int]) -> None:
    """A repeated or swapped frame time is an error naming its line (never a clock offset)."""
    bad = np.flatnonzero(np.diff(t_ns) <= 0)
    if bad.size:
        i = int(bad[0]) + 1
        what = "repeats the previous one" if t_ns[i] == t_ns[i - 1] else "goes backwards"
        raise VinkitError(f"timestamp {int(t_ns[i])} {what}; camera timestamps must be strictly increasing",
                          path, lines[i])


@dataclass
class EurocDataset:
    """An EuRoC-layout recording (real or simulated). Times are relative to ``t_origin_ns``."""

    root: Path
    imu: ImuData
    imu_noise: ImuNoise
    imu_rate_hz: float
    cameras: list[CameraStream]
    ground_truth: GroundTruth | None
    features: FeatureTracks | None
    t_origin_ns: int
    warnings: list[str]


def _mav0(path: Path) -> Path:
    if not path.exists():
        raise VinkitError("dataset folder not found (expected an EuRoC folder with mav0/)", source=path)
    for candidate in (path / "mav0", path):
        if (candidate / "imu0").is_dir():
            return candidate
    raise VinkitError("no imu0/ folder (expected the EuRoC ASL layout DIR/mav0/imu0/data.csv)", path)


def load_euroc(
    path: str | Path, load_features: bool = True, missing_images: str = "trim",
    load_ground_truth: bool = True, require_calibration: bool = True,
) -> EurocDataset:
    """Load an EuRoC ASL folder: IMU, cameras (images lazily), ground truth and features if present.

    ``missing_images`` is passed to :func:`read_camera_csv`; what was trimmed is listed in
    ``EurocDataset.warnings``. ``load_ground_truth=False`` does not read (or check) the ground
    truth, for a caller that never uses it (``ground_truth`` is then None).
    ``require_calibration=False`` accepts cameras without ``sensor.yaml`` (``calib`` is then None),
    for a caller that only looks at times (``vinkit info`` on a ROS bag).
    """
    mav0 = _mav0(Path(path))
    imu = read_imu_csv(mav0 / "imu0" / "data.csv")
    origin = imu.t_origin_ns
    imu_yaml = mav0 / "imu0" / "sensor.yaml"
    if not imu_yaml.is_file():
        raise VinkitError("file not found (needed for the IMU noise model and rate)", imu_yaml)
    noise, rate = read_imu_yaml(imu_yaml)
    cameras = []
    warnings: list[str] = []
    for cam_dir in sorted(mav0.glob("cam[0-9]")):
        t_ns, names = read_camera_csv(cam_dir, missing_images, warnings)
        yaml_path = cam_dir / "sensor.yaml"
        calib = read_camera_yaml(yaml_path) if require_calibration or yaml_path.is_file() else None
        cameras.append(CameraStream(cam_dir.name, cam_dir, calib, t_ns, ns_to_s(t_ns, origin), names))
    gt_csv = mav0 / "state_groundtruth_estimate0" / "data.csv"
    gt = read_groundtruth_csv(gt_csv, origin) if load_ground_truth and gt_csv.is_file() else None
    feat_csv = mav0 / "features.csv"
    features = read_features_csv(feat_csv) if load_features and feat_csv.is_file() else None
    return EurocDataset(mav0, imu, noise, rate, cameras, gt, features, origin, warnings)


# --------------------------------------------------------------------------------------- writers


def write_imu_csv(path: str | Path, imu: ImuData) -> None:
    """Write ``imu0/data.csv`` in EuRoC format (absolute integer-ns timestamps)."""
    t_ns = imu.t_ns
    with Path(path).open("w") as fh:
        fh.write("#timestamp [ns],w_RS_S_x [rad s^-1],w_RS_S_y [rad s^-1],w_RS_S_z [rad s^-1],"
                 "a_RS_S_x [m s^-2],a_RS_S_y [m s^-2],a_RS_S_z [m s^-2]\n")
        for k in range(len(t_ns)):
            fh.write(f"{t_ns[k]}," + _row(imu.gyro[k], imu.accel[k]) + "\n")


def write_groundtruth_csv(path: str | Path, gt: GroundTruth) -> None:
    """Write ``state_groundtruth_estimate0/data.csv`` (position, q_wxyz, velocity, biases)."""
    t_ns = s_to_ns(gt.t, gt.t_origin_ns)
    with Path(path).open("w") as fh:
        fh.write("#timestamp, p_RS_R_x [m], p_RS_R_y [m], p_RS_R_z [m], q_RS_w [], q_RS_x [], "
                 "q_RS_y [], q_RS_z [], v_RS_R_x [m s^-1], v_RS_R_y [m s^-1], v_RS_R_z [m s^-1], "
                 "b_w_RS_S_x [rad s^-1], b_w_RS_S_y [rad s^-1], b_w_RS_S_z [rad s^-1], "
                 "b_a_RS_S_x [m s^-2], b_a_RS_S_y [m s^-2], b_a_RS_S_z [m s^-2]\n")
        for k in range(len(t_ns)):
            fh.write(f"{t_ns[k]}," + _row(gt.p[k], rot_to_quat(gt.R[k]), gt.v[k], gt.bg[k], gt.ba[k]) + "\n")


def _row(*parts: Array) -> str:
    """Comma-joined values with round-trip float precision."""
    return ",".join(f"{x:.17g}" for x in np.concatenate(parts))


def _matrix_node(T: Array) -> dict:
    return {"cols": 4, "rows": 4, "data": [float(x) for x in np.asarray(T).ravel()]}


def write_camera_yaml(path: str | Path, calib: CameraCalibration, comment: str = "vinkit") -> None:
    """Write a Kalibr/EuRoC camera ``sensor.yaml`` that :func:`read_camera_yaml` reads back exactly."""
    data = {
        "sensor_type": "camera", "comment": comment, "T_BS": _matrix_node(calib.T_BS),
        "rate_hz": float(calib.rate_hz), "resolution": list(calib.resolution),
        "camera_model": "pinhole", "intrinsics": [float(x) for x in calib.intrinsics],
        "distortion_model": calib.distortion_model,
        "distortion_coefficients": [float(x) for x in calib.distortion],
    }
    Path(path).write_text("%YAML:1.0\n" + yaml.safe_dump(data, sort_keys=False))


def write_imu_yaml(path: str | Path, noise: ImuNoise, rate_hz: float, comment: str = "vinkit") -> None:
    """Write an EuRoC IMU ``sensor.yaml`` with the Kalibr noise densities."""
    data = {
        "sensor_type": "imu", "comment": comment, "T_BS": _matrix_node(np.eye(4)),
        "rate_hz": float(rate_hz),
        "gyroscope_noise_density": float(noise.sigma_g), "gyroscope_random_walk": float(noise.sigma_bg),
        "accelerometer_noise_density": float(noise.sigma_a),
        "accelerometer_random_walk": float(noise.sigma_ba),
    }
    Path(path).write_text("%YAML:1.0\n" + yaml.safe_dump(data, sort_keys=False))
