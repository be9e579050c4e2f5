"""One way in for every command: an EuRoC folder or a ROS bag, with the user's calibration.

:func:`open_recording` reads either layout into an :class:`~vinkit.datasets.euroc.EurocDataset`
and applies :class:`RecordingOptions`: a replacement camera calibration (e.g. a Kalibr
``camchain.yaml``), the camera-IMU time shift (Kalibr ``timeshift_cam_imu``:
``t_imu = t_cam + shift``), a replacement IMU noise model, and a bag's topics.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path

from vinkit.datasets.euroc import EurocDataset, load_euroc
from vinkit.datasets.rosbag import is_bag, load_bag
from vinkit.datasets.types import FeatureTracks, ns_to_s
from vinkit.errors import VinkitError
from vinkit.sensors import CameraCalibration, ImuNoise


@dataclass
class RecordingOptions:
    """What a user may say about a recording that the recording does not (or not rightly) say.

    Attributes:
        calibs: camera calibrations, ``cam0`` first; replace the folder's ``sensor.yaml``.
        time_shift_s: camera-to-IMU clock shift [s] added to every camera (and feature) time.
        imu_noise: replaces ``imu0/sensor.yaml``'s noise densities.
        imu_topic, cam_topics: a bag's topics (default: auto-detected).
    """

    calibs: list[CameraCalibration] | None = None
    time_shift_s: float = 0.0
    imu_noise: ImuNoise | None = None
    imu_topic: str | None = None
    cam_topics: list[str] | None = None


def open_recording(
    path: str | Path, options: RecordingOptions | None = None, *, load_features: bool = True,
    load_ground_truth: bool = True, require_calibration: bool = True,
) -> EurocDataset:
    """Load the EuRoC folder or ROS bag at ``path`` and apply ``options``.

    Cameras beyond the given calibration's are dropped, with a warning in ``warnings``.
    """
    opts = options or RecordingOptions()
    path = Path(path)
    if is_bag(path):
        ds = load_bag(path, opts.imu_topic, opts.cam_topics, opts.calibs, opts.imu_noise, require_calibration)
    else:
        if opts.imu_topic is not None or opts.cam_topics is not None:
            raise VinkitError("--imu-topic/--cam-topic apply to ROS bags only, this is a folder", source=path)
        ds = load_euroc(path, load_features=load_features, load_ground_truth=load_ground_truth,
                        require_calibration=require_calibration and opts.calibs is None)
        if opts.calibs is not None:
            _replace_calibration(ds, opts.calibs)
        if opts.imu_noise is not None:
            ds.imu_noise = opts.imu_noise
    if opts.time_shift_s:
        _shift_cameras(ds, opts.time_shift_s)
    return ds


def _replace_calibration(ds: EurocDataset, calibs: list[CameraCalibration]) -> None:
    if len(calibs) < len(ds.cameras):
        dropped = [c.name for c in ds.cameras[len(calibs):]]
        ds.warnings.append(f"the calibration has {len(calibs)} camera(s): {', '.join(dropped)} ignored")
    for cam, calib in zip(ds.cameras, calibs, strict=False):
        w, h = calib.resolution
        if cam.calib is not None and tuple(cam.calib.resolution) != (w, h):
            raise VinkitError(f"{cam.name}: the calibration is for {w}x{h} images, the recording's "
                              f"sensor.yaml says {cam.calib.resolution[0]}x{cam.calib.resolution[1]}",
                              source=cam.folder)
    ds.cameras = [dataclasses.replace(c, calib=calibs[i]) for i, c in enumerate(ds.cameras) if i < len(calibs)]
    if ds.features is not None:
        ds.features = ds.features.select(ds.features.cam_id < len(calibs))


def shift_tracks(tracks: FeatureTracks, shift_s: float) -> FeatureTracks:
    """``tracks`` with ``shift_s`` [s] (Kalibr ``timeshift_cam_imu``) added to every time."""
    return dataclasses.replace(tracks, t_ns=tracks.t_ns + int(round(shift_s * 1e9)))


def _shift_cameras(ds: EurocDataset, shift_s: float) -> None:
    shift_ns = int(round(shift_s * 1e9))
    for i, cam in enumerate(ds.cameras):
        t_ns = cam.t_ns + shift_ns
        ds.cameras[i] = dataclasses.replace(cam, t_ns=t_ns, t=ns_to_s(t_ns, ds.t_origin_ns))
    if ds.features is not None:
        ds.features = shift_tracks(ds.features, shift_s)
