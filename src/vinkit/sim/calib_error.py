"""Calibration errors with a known truth: what a user with a slightly wrong calibration file has.

``vinkit simulate`` and ``vinkit render`` generate their data with the TRUE calibration (the
camera rig preset) and, with ``calib_error`` (``--calib-error "rot=2deg,trans=3cm,focal=1%,td=8ms"``),
write a PERTURBED one: each camera's ``sensor.yaml`` and the camera timestamps of ``camN/data.csv``
(and ``features.csv``) are what the wrong calibration says. The truth is written next to the data::

    DIR/mav0/calib_truth.yaml       the spec, the true calibration and the error applied, per camera
    DIR/mav0/camchain_truth.yaml    Kalibr camchain of the true calibration (timeshift_cam_imu = td)

Conventions of the error applied to camera ``i`` (true -> reported, i.e. written):

* rotation: ``R_BS_reported = R_BS_true @ Exp(rotation_rad)`` (a right perturbation of the
  camera-to-body rotation, ``../shared/CONVENTIONS.md``); ``|rotation_rad|`` is exactly ``rot``,
  about a random axis.
* translation: ``p_BS_reported = p_BS_true + translation_m`` (body frame); ``|translation_m|`` is
  exactly ``trans``, in a random direction.
* focal: ``(fu, fv)_reported = focal_factor * (fu, fv)_true`` with ``focal_factor = 1 +/- focal``
  (random sign, one factor for both axes).
* center: ``(cu, cv)_reported = (cu, cv)_true + center_shift_px``, ``|center_shift_px|`` exactly
  ``center``, in a random direction.
* td (Kalibr ``timeshift_cam_imu``, ``t_imu = t_cam + shift``): the camera timestamps written are
  the true (IMU-clock) exposure times minus ``td``, so ``t_true = t_written + td``; the reported
  calibration (``sensor.yaml``) says nothing of a shift, the true one has ``timeshift_cam_imu = td``.
  ``td`` is applied in whole nanoseconds (``td_ns``) and may be negative.

Pixels are the true projections (the data do not change); a simulation's ``x_norm, y_norm`` are the
pixels undistorted with the reported intrinsics when ``focal`` or ``center`` is given (what the
user would compute), else the simulator's own. The random draws come from child 5 of
``SeedSequence(seed)``, a stream neither the simulator nor the renderer uses otherwise, and do not
depend on which keys are given: the same seed gives the same axes and directions.
"""

from __future__ import annotations

import dataclasses
import re
from dataclasses import dataclass
from decimal import Decimal, InvalidOperation
from pathlib import Path

import numpy as np
import yaml

from vinkit.datasets.kalibr import write_camchain
from vinkit.datasets.yamlfile import load_yaml_mapping
from vinkit.errors import VinkitError
from vinkit.geometry.so3 import Array, Exp
from vinkit.sensors import CameraCalibration

#: The ``--calib-error`` grammar, for help texts and error messages.
CALIB_ERROR_GRAMMAR = (
    "comma-separated KEY=VALUE items, any subset of: rot=ANGLE (deg, rad or mrad), "
    "trans=LENGTH (m, cm or mm), focal=FRACTION (1% or 0.01: focal lengths scaled by 1 +/- it), "
    "center=PIXELS (px: principal point shift), td=TIME (s, ms or us, may be negative: "
    "t_true = t_written + td); e.g. 'rot=2deg,trans=3cm,focal=1%,td=8ms'")

#: Key -> (unit -> factor to the stored unit); ``""`` is a number without a unit.
_UNITS: dict[str, dict[str, Decimal]] = {
    "rot": {"deg": Decimal(1), "rad": Decimal(1), "mrad": Decimal("0.001")},
    "trans": {"m": Decimal(1), "cm": Decimal("0.01"), "mm": Decimal("0.001")},
    "focal": {"%": Decimal("0.01"), "": Decimal(1)},
    "center": {"px": Decimal(1), "": Decimal(1)},
    "td": {"s": Decimal(10**9), "ms": Decimal(10**6), "us": Decimal(10**3)},
}
_TOKEN = re.compile(r"^\s*([A-Za-z]+)\s*=\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*([A-Za-z%]*)\s*$")
#: Child of ``SeedSequence(seed)`` the draws come from (the simulator uses 0-2, the renderer 0-4).
_SEED_CHILD = 5
#: Names of the files written next to the data (in ``mav0``): the truth and its Kalibr camchain.
CALIB_TRUTH_FILE, CAMCHAIN_TRUTH_FILE = "calib_truth.yaml", "camchain_truth.yaml"


@dataclass(frozen=True)
class CalibError:
    """Sizes of a calibration error (:func:`parse_calib_error`); zero fields are not applied.

    Attributes:
        rot_rad: rotation angle [rad]; trans_m: translation length [m]; focal: relative focal
        error (0.01 = 1 %); center_px: principal point shift [px]; td_ns: camera time offset [ns].
    """

    rot_rad: float = 0.0
    trans_m: float = 0.0
    focal: float = 0.0
    center_px: float = 0.0
    td_ns: int = 0

    @property
    def td_s(self) -> float:
        """Camera time offset [s]."""
        return self.td_ns / 1e9

    @property
    def intrinsic(self) -> bool:
        """Whether the intrinsics (focal lengths or principal point) are perturbed."""
        return self.focal != 0.0 or self.center_px != 0.0


def parse_calib_error(text: str, source: str = "--calib-error") -> CalibError:
    """The :class:`CalibError` of ``text`` in the :data:`CALIB_ERROR_GRAMMAR`
    (``"rot=2deg,trans=3cm,focal=1%,td=8ms"``); a :class:`VinkitError` naming the bad token otherwise."""
    if not isinstance(text, str) or not text.strip():
        raise VinkitError(f"empty calibration error {text!r}; expected {CALIB_ERROR_GRAMMAR}", source=source)
    values: dict[str, Decimal] = {}
    for token in text.split(","):
        match = _TOKEN.match(token)

        def bad(why: str, token: str = token) -> VinkitError:
            return VinkitError(f"{why} in {token.strip()!r}; expected {CALIB_ERROR_GRAMMAR}", source=source)

        if match is None:
            raise bad("not KEY=NUMBER[UNIT]")
        key, number, unit = match.group(1).lower(), match.group(2), match.group(3).lower()
        if key not in _UNITS:
            raise bad(f"unknown key {key!r}")
        if key in values:
            raise bad(f"{key} given twice")
        if unit not in _UNITS[key]:
            units = [u for u in _UNITS[key] if u]
            raise bad(f"{key} needs a unit of {units}" if not unit else f"unit {unit!r} is not one of {units}")
        try:
            value = Decimal(number) * _UNITS[key][unit]
        except InvalidOperation:  # pragma: no cover - the pattern only lets numbers through
            raise bad("not a number") from None
        if key != "td" and value < 0:
            raise bad(f"{key} is a size and must be >= 0")
        if key == "focal" and value >= 1:
            raise bad("focal must be below 100 %")
        if key == "rot" and unit == "deg":
            value = Decimal(np.deg2rad(float(value)))
        values[key] = value
    return CalibError(rot_rad=float(values.get("rot", 0)), trans_m=float(values.get("trans", 0)),
                      focal=float(values.get("focal", 0)), center_px=float(values.get("center", 0)),
                      td_ns=int(values.get("td", Decimal(0)).to_integral_value()))


@dataclass(frozen=True)
class CameraError:
    """The error applied to one camera (module docstring for the conventions).

    Attributes:
        rotation_rad: (3,) rotation vector, ``R_BS_reported = R_BS_true @ Exp(rotation_rad)``.
        translation_m: (3,) ``p_BS_reported - p_BS_true`` in the body frame [m].
        focal_factor: ``fu_reported / fu_true = fv_reported / fv_true``.
        center_shift_px: (2,) ``(cu, cv)_reported - (cu, cv)_true`` [px].
    """

    rotation_rad: Array
    translation_m: Array
    focal_factor: float
    center_shift_px: Array

    def apply(self, calib: CameraCalibration) -> CameraCalibration:
        """The reported calibration of the true ``calib``."""
        T = np.array(calib.T_BS, dtype=float)
        T[:3, :3] = T[:3, :3] @ Exp(self.rotation_rad)
        T[:3, 3] = T[:3, 3] + self.translation_m
        fu, fv, cu, cv = calib.intrinsics
        s, (du, dv) = self.focal_factor, self.center_shift_px
        intrinsics = (float(s * fu), float(s * fv), float(cu + du), float(cv + dv))
        return dataclasses.replace(calib, T_BS=T, intrinsics=intrinsics)

    def to_dict(self) -> dict:
        return {"rotation_rad": [float(x) for x in self.rotation_rad],
                "translation_m": [float(x) for x in self.translation_m],
                "focal_factor": float(self.focal_factor),
                "center_shift_px": [float(x) for x in self.center_shift_px]}


@dataclass(frozen=True)
class AppliedCalibError:
    """A spec, its sizes and the per-camera errors drawn from a seed (:func:`draw_calib_error`)."""

    spec: str
    error: CalibError
    cameras: tuple[CameraError, ...]

    @property
    def td_ns(self) -> int:
        """``t_true - t_written`` of every camera timestamp [ns]."""
        return self.error.td_ns

    def reported(self, true_calibs: list[CameraCalibration]) -> list[CameraCalibration]:
        """The calibrations written, one per true calibration."""
        return [e.apply(c) for c, e in zip(true_calibs, self.cameras, strict=True)]


def _unit(rng: np.random.Generator, n: int) -> Array:
    v = rng.standard_normal(n)
    return v / np.linalg.norm(v)


def draw_calib_error(spec: str, n_cameras: int, seed: int) -> AppliedCalibError:
    """Per-camera errors of ``spec`` (:func:`parse_calib_error`), reproducible from ``seed``: axes,
    directions and signs are drawn in the same order whatever the spec, so only sizes change."""
    error = parse_calib_error(spec)
    rng = np.random.default_rng(np.random.SeedSequence(int(seed)).spawn(_SEED_CHILD + 1)[_SEED_CHILD])
    cameras = []
    for _ in range(n_cameras):
        axis, direction = _unit(rng, 3), _unit(rng, 3)
        sign = 1.0 if rng.random() < 0.5 else -1.0
        phi = rng.uniform(0.0, 2.0 * np.pi)
        cameras.append(CameraError(error.rot_rad * axis, error.trans_m * direction, 1.0 + sign * error.focal,
                                   error.center_px * np.array([np.cos(phi), np.sin(phi)])))
    return AppliedCalibError(spec, error, tuple(cameras))


def _calib_dict(c: CameraCalibration) -> dict:
    return {"intrinsics": [float(x) for x in c.intrinsics], "distortion_model": c.distortion_model,
            "distortion": [float(x) for x in c.distortion], "resolution": [int(x) for x in c.resolution],
            "T_BS": np.asarray(c.T_BS, dtype=float).tolist(), "rate_hz": float(c.rate_hz)}


def write_calib_truth(mav0: str | Path, true_calibs: list[CameraCalibration], applied: AppliedCalibError) -> None:
    """``mav0/calib_truth.yaml`` (spec, td, per camera the true calibration and the error) and
    ``mav0/camchain_truth.yaml`` (Kalibr camchain of the true calibration, ``timeshift_cam_imu = td``)."""
    mav0 = Path(mav0)
    td_s = applied.td_ns / 1e9
    data = {
        "spec": applied.spec,
        "convention": "data generated with the true calibration; sensor.yaml and the camera timestamps "
                      "report the perturbed one: R_BS_reported = R_BS_true Exp(rotation_rad), p_BS_reported = "
                      "p_BS_true + translation_m, (fu, fv)_reported = focal_factor (fu, fv)_true, (cu, cv)_reported"
                      " = (cu, cv)_true + center_shift_px, t_true = t_written + td (Kalibr timeshift_cam_imu)",
        "td_s": td_s, "td_ns": int(applied.td_ns),
        "cameras": {f"cam{i}": {"true_calibration": _calib_dict(c), "error": e.to_dict()}
                    for i, (c, e) in enumerate(zip(true_calibs, applied.cameras, strict=True))},
    }
    (mav0 / CALIB_TRUTH_FILE).write_text(yaml.safe_dump(data, sort_keys=False))
    write_camchain(mav0 / CAMCHAIN_TRUTH_FILE, true_calibs, [td_s] * len(true_calibs))


@dataclass(frozen=True)
class CalibTruth:
    """What ``calib_truth.yaml`` says (:func:`read_calib_truth`)."""

    spec: str
    td_ns: int
    calibs: list[CameraCalibration]
    errors: list[CameraError]


def read_calib_truth(path: str | Path) -> CalibTruth:
    """The true calibrations and the errors of a ``calib_truth.yaml`` (a file or its ``mav0`` / dataset folder)."""
    path = Path(path)
    if path.is_dir():
        path = path / CALIB_TRUTH_FILE if (path / CALIB_TRUTH_FILE).is_file() else path / "mav0" / CALIB_TRUTH_FILE
    data = load_yaml_mapping(path, CALIB_TRUTH_FILE)
    try:
        cams = data["cameras"]
        names = sorted(cams, key=lambda k: int(str(k)[3:]))
        calibs, errors = [], []
        for name in names:
            t, e = cams[name]["true_calibration"], cams[name]["error"]
            calibs.append(CameraCalibration(tuple(float(x) for x in t["intrinsics"]), str(t["distortion_model"]),
                                            tuple(float(x) for x in t["distortion"]),
                                            (int(t["resolution"][0]), int(t["resolution"][1])),
                                            np.array(t["T_BS"], dtype=float), float(t["rate_hz"])))
            errors.append(CameraError(np.array(e["rotation_rad"], float), np.array(e["translation_m"], float),
                                      float(e["focal_factor"]), np.array(e["center_shift_px"], float)))
        return CalibTruth(str(data["spec"]), int(data["td_ns"]), calibs, errors)
    except (KeyError, TypeError, ValueError, IndexError) as exc:
        raise VinkitError(f"not a calib_truth.yaml ({type(exc).__name__}: {exc})", source=path) from None
