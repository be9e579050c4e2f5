"""Camera models as Kalibr/EuRoC define them: pinhole + radial-tangential or equidistant distortion.

Coordinates (``../shared/CONVENTIONS.md``): pixels ``uv`` with the origin at the centre of the
top-left pixel; *normalized* coordinates ``xy = (X/Z, Y/Z)`` of a point ``P_C`` in the camera frame
(undistorted); *distorted normalized* coordinates ``xy_d = d(xy)`` so that ``uv = K [xy_d; 1]``.

* ``radial-tangential`` (``k1 k2 p1 p2``, OpenCV's first four coefficients)::

      r2 = x^2 + y^2,  c = 1 + k1 r2 + k2 r2^2
      x_d = c x + 2 p1 x y + p2 (r2 + 2 x^2),   y_d = c y + p1 (r2 + 2 y^2) + 2 p2 x y

* ``equidistant`` (``k1 k2 k3 k4``, OpenCV ``cv2.fisheye``)::

      r = |xy|, theta = atan(r), theta_d = theta (1 + k1 t^2 + k2 t^4 + k3 t^6 + k4 t^8)
      xy_d = (theta_d / r) xy

* ``none``: ``xy_d = xy``.

Every map is vectorized over ``(N, 2)`` / ``(N, 3)`` arrays and has an analytic Jacobian; the
inverse of the distortion is solved by Gauss-Newton (radial-tangential) or Newton on ``theta``
(equidistant) to float64 precision, not the fixed few iterations of ``cv2.undistortPoints``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from vinkit.errors import VinkitError
from vinkit.geometry import T_inv, skew
from vinkit.geometry.so3 import Array
from vinkit.sensors import CameraCalibration

#: Distortion models and the number of coefficients each takes.
DISTORTION_MODELS = {"radial-tangential": 4, "equidistant": 4, "none": 0}
_ALIASES = {"radtan": "radial-tangential", "plumb_bob": "radial-tangential",
            "fisheye": "equidistant", "equi": "equidistant", "pinhole": "none"}

#: Convergence tolerance of the iterative undistortion [normalized units] and its iteration cap.
_UNDISTORT_TOL = 1e-13
_UNDISTORT_MAX_ITER = 30


def _as_points(a: ArrayLike, dim: int, name: str) -> Array:
    """``a`` as a float ``(N, dim)`` array (a single point becomes ``(1, dim)``)."""
    arr = np.asarray(a, dtype=float)
    if arr.ndim == 1:
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != dim:
        raise VinkitError(f"{name} must have shape (N, {dim}), got {np.shape(a)}")
    return arr


@dataclass(frozen=True)
class CameraModel:
    """Pinhole camera with lens distortion, plus its pose ``T_BC`` in the body (IMU) frame.

    Attributes:
        intrinsics: ``(fu, fv, cu, cv)`` [px].
        distortion_model: ``"radial-tangential"``, ``"equidistant"`` or ``"none"``.
        distortion: coefficients of that model (4 or 0).
        resolution: ``(width, height)`` [px].
        T_BC: 4x4 pose of the camera in the body frame (Kalibr's ``T_BS``).
    """

    intrinsics: tuple[float, float, float, float]
    distortion_model: str
    distortion: tuple[float, ...]
    resolution: tuple[int, int]
    T_BC: Array

    def __post_init__(self) -> None:
        model = _ALIASES.get(self.distortion_model, self.distortion_model)
        if model not in DISTORTION_MODELS:
            raise VinkitError(f"distortion_model must be one of {sorted(DISTORTION_MODELS)}, "
                              f"got {self.distortion_model!r}")
        if len(self.distortion) != DISTORTION_MODELS[model]:
            raise VinkitError(f"{model} distortion takes {DISTORTION_MODELS[model]} coefficients, "
                              f"got {len(self.distortion)}")
        fu, fv, _, _ = self.intrinsics
        if not (fu > 0 and fv > 0):
            raise VinkitError(f"focal lengths must be > 0, got fu={fu}, fv={fv}")
        object.__setattr__(self, "distortion_model", model)
        object.__setattr__(self, "T_BC", np.asarray(self.T_BC, dtype=float))

    @classmethod
    def from_calibration(cls, calib: CameraCalibration) -> CameraModel:
        """Model of a :class:`vinkit.sensors.CameraCalibration` (e.g. from ``sensor.yaml``)."""
        return cls(tuple(float(v) for v in calib.intrinsics), calib.distortion_model,
                   tuple(float(v) for v in calib.distortion),
                   (int(calib.resolution[0]), int(calib.resolution[1])), calib.T_BS)

    @property
    def K(self) -> Array:
        """3x3 camera matrix."""
        fu, fv, cu, cv = self.intrinsics
        return np.array([[fu, 0.0, cu], [0.0, fv, cv], [0.0, 0.0, 1.0]])

    @property
    def focal(self) -> float:
        """Mean focal length ``(fu + fv) / 2`` [px]: converts normalized distances to pixels."""
        return 0.5 * (self.intrinsics[0] + self.intrinsics[1])

    # ----------------------------------------------------------------------------- distortion
    def distort(self, xy: ArrayLike, jacobian: bool = False) -> Array | tuple[Array, Array]:
        """Distorted normalized coordinates ``xy_d = d(xy)`` of undistorted ``xy`` (N, 2).

        With ``jacobian=True`` also returns ``d xy_d / d xy`` (N, 2, 2).
        """
        xy = _as_points(xy, 2, "xy")
        if self.distortion_model == "radial-tangential":
            out, J = _radtan(xy, self.distortion)
        elif self.distortion_model == "equidistant":
            out, J = _equidistant(xy, self.distortion)
        else:
            out, J = xy.copy(), np.broadcast_to(np.eye(2), (len(xy), 2, 2)).copy()
        return (out, J) if jacobian else out

    def _undistort_normalized(self, xy_d: Array) -> Array:
        """Inverse of :meth:`distort` to ``_UNDISTORT_TOL`` (iterative; model-specific start)."""
        if self.distortion_model == "none":
            return xy_d.copy()
        if self.distortion_model == "equidistant":
            return _equidistant_inverse(xy_d, self.distortion)
        xy = xy_d.copy()
        for _ in range(_UNDISTORT_MAX_ITER):
            f, J = _radtan(xy, self.distortion)
            r = xy_d - f
            det = J[:, 0, 0] * J[:, 1, 1] - J[:, 0, 1] * J[:, 1, 0]
            # Explicit 2x2 solve: several times faster than a batched np.linalg.solve.
            step = np.column_stack([J[:, 1, 1] * r[:, 0] - J[:, 0, 1] * r[:, 1],
                                    J[:, 0, 0] * r[:, 1] - J[:, 1, 0] * r[:, 0]]) / det[:, None]
            xy += step
            if not np.any(np.abs(step) > _UNDISTORT_TOL):
                break
        return xy

    # ----------------------------------------------------------------------------- pixels
    def normalized_to_pixel(
        self, xy: ArrayLike, jacobian: bool = False
    ) -> Array | tuple[Array, Array]:
        """Pixels ``uv = K [d(xy); 1]`` of undistorted normalized ``xy``; Jacobian ``d uv/d xy``."""
        xy_d, J_d = self.distort(xy, jacobian=True)
        fu, fv, cu, cv = self.intrinsics
        uv = xy_d * [fu, fv] + [cu, cv]
        if not jacobian:
            return uv
        return uv, J_d * np.array([fu, fv])[None, :, None]

    def undistort(self, uv: ArrayLike, jacobian: bool = False) -> Array | tuple[Array, Array]:
        """Undistorted normalized coordinates ``xy`` (N, 2) of pixels ``uv`` (N, 2).

        The exact inverse of :meth:`normalized_to_pixel` (NaN for fisheye pixels whose ray is 90 deg
        or more off the optical axis); with ``jacobian=True`` also returns
        ``d xy / d uv`` (N, 2, 2), the inverse of the forward Jacobian at the solution.
        """
        uv = _as_points(uv, 2, "uv")
        fu, fv, cu, cv = self.intrinsics
        xy = self._undistort_normalized((uv - [cu, cv]) / [fu, fv])
        if not jacobian:
            return xy
        _, J = self.normalized_to_pixel(xy, jacobian=True)
        return xy, np.linalg.inv(J)

    def unproject(self, uv: ArrayLike) -> Array:
        """Rays ``[x, y, 1]`` (N, 3) in the camera frame through pixels ``uv`` (N, 2)."""
        xy = self.undistort(uv)
        return np.hstack([xy, np.ones((len(xy), 1))])

    def project(self, P_C: ArrayLike, jacobian: bool = False) -> Array | tuple[Array, Array]:
        """Pixels ``uv`` (N, 2) of points ``P_C`` (N, 3) in the camera frame [m].

        Points with ``Z <= 0`` (behind the camera) give NaN. With ``jacobian=True`` also returns
        ``d uv / d P_C`` (N, 2, 3) = ``d uv/d xy @ [[1/Z, 0, -X/Z^2], [0, 1/Z, -Y/Z^2]]``.
        """
        P = _as_points(P_C, 3, "P_C")
        z = np.where(P[:, 2] > 0.0, P[:, 2], np.nan)
        xy = P[:, :2] / z[:, None]
        uv, J_uv_xy = self.normalized_to_pixel(xy, jacobian=True)
        if not jacobian:
            return uv
        J_xy_P = np.zeros((len(P), 2, 3))
        J_xy_P[:, 0, 0] = J_xy_P[:, 1, 1] = 1.0 / z
        J_xy_P[:, :, 2] = -xy / z[:, None]
        return uv, J_uv_xy @ J_xy_P

    # ----------------------------------------------------------------------------- images
    def in_image(self, uv: ArrayLike, border: float = 0.0) -> np.ndarray:
        """Boolean mask of pixels at least ``border`` px inside the image (pixel centres 0..W-1)."""
        uv = _as_points(uv, 2, "uv")
        w, h = self.resolution
        return ((uv[:, 0] >= border) & (uv[:, 0] <= w - 1 - border)
                & (uv[:, 1] >= border) & (uv[:, 1] <= h - 1 - border))

    def check_image(self, image: np.ndarray, source: str | None = None) -> None:
        """Raise :class:`VinkitError` unless ``image`` is a 2-D array of size ``resolution``."""
        w, h = self.resolution
        if image.ndim != 2:
            raise VinkitError(f"expected a grayscale image (H, W), got shape {image.shape}", source)
        if image.shape != (h, w):
            raise VinkitError(f"image is {image.shape[1]}x{image.shape[0]} px but the calibration "
                              f"resolution is {w}x{h} px", source)


def relative_pose(cam_a: CameraModel, cam_b: CameraModel) -> Array:
    """``T_CbCa`` (4x4): maps points in camera a to camera b, ``inv(T_BCb) @ T_BCa``.

    For a EuRoC stereo rig ``relative_pose(cam0, cam1)`` is cam0 in cam1, baseline ~0.11 m along x.
    """
    return T_inv(cam_b.T_BC) @ cam_a.T_BC


def essential_matrix(T_CbCa: ArrayLike) -> Array:
    """``E = [p]_x R`` with ``[x_b; 1]^T E [x_a; 1] = 0`` for ``P_b = R P_a + p`` (FnT eq. 4.1)."""
    T = np.asarray(T_CbCa, dtype=float)
    return skew(T[:3, 3]) @ T[:3, :3]


def epipolar_distance(E: ArrayLike, xy_a: ArrayLike, xy_b: ArrayLike) -> Array:
    """Distance (normalized units) of ``xy_b`` to the epipolar line ``E [xy_a; 1]`` in image b.

    Multiply by camera b's :attr:`CameraModel.focal` for pixels of an ideal (undistorted) image.
    """
    a, b = _as_points(xy_a, 2, "xy_a"), _as_points(xy_b, 2, "xy_b")
    lines = a @ np.asarray(E, dtype=float)[:, :2].T + np.asarray(E, dtype=float)[:, 2]
    b = np.hstack([b, np.ones((len(b), 1))])
    return np.abs(np.sum(lines * b, axis=1)) / np.hypot(lines[:, 0], lines[:, 1])


def inverse_depth(T_ba: ArrayLike, xy_a: ArrayLike, xy_b: ArrayLike) -> Array:
    """Inverse depth ``1/Z_a`` [1/m] in camera a of matched normalized points, least squares.

    From ``P_b = Z_a (R m_a + rho t)`` with ``m_a = [xy_a; 1]``: ``m_b x (R m_a + rho t) = 0``,
    so ``rho = -((m_b x t) . (m_b x R m_a)) / |m_b x t|^2``. Negative values mean the match lies
    beyond the infinity point on its epipolar line (impossible for a real point).
    """
    T = np.asarray(T_ba, dtype=float)
    a, b = _as_points(xy_a, 2, "xy_a"), _as_points(xy_b, 2, "xy_b")
    mb = np.hstack([b, np.ones((len(b), 1))])
    Rma = np.hstack([a, np.ones((len(a), 1))]) @ T[:3, :3].T
    bt = np.cross(mb, T[:3, 3])
    return -np.sum(bt * np.cross(mb, Rma), axis=1) / np.sum(bt * bt, axis=1)


# --------------------------------------------------------------------------------- distortion maps
def _radtan(xy: Array, k: tuple[float, ...]) -> tuple[Array, Array]:
    """Radial-tangential distortion and its Jacobian (N, 2, 2)."""
    k1, k2, p1, p2 = k
    x, y = xy[:, 0], xy[:, 1]
    r2 = x * x + y * y
    c = 1.0 + k1 * r2 + k2 * r2 * r2
    dc = 2.0 * (k1 + 2.0 * k2 * r2)  # d c / d r2 times 2 (d r2 / dx = 2x)
    out = np.column_stack([c * x + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x),
                           c * y + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y])
    J = np.empty((len(xy), 2, 2))
    off = dc * x * y + 2.0 * p1 * x + 2.0 * p2 * y
    J[:, 0, 0] = c + dc * x * x + 2.0 * p1 * y + 6.0 * p2 * x
    J[:, 0, 1] = off
    J[:, 1, 0] = off
    J[:, 1, 1] = c + dc * y * y + 6.0 * p1 * y + 2.0 * p2 * x
    return out, J


def _theta_d(theta: Array, k: tuple[float, ...]) -> tuple[Array, Array]:
    """Equidistant ``theta_d(theta)`` and its derivative."""
    k1, k2, k3, k4 = k
    t2 = theta * theta
    poly = 1.0 + t2 * (k1 + t2 * (k2 + t2 * (k3 + t2 * k4)))
    dpoly = 1.0 + t2 * (3.0 * k1 + t2 * (5.0 * k2 + t2 * (7.0 * k3 + t2 * 9.0 * k4)))
    return theta * poly, dpoly


def _equidistant(xy: Array, k: tuple[float, ...]) -> tuple[Array, Array]:
    """Equidistant (Kannala-Brandt as Kalibr/OpenCV use it) distortion and its Jacobian."""
    r = np.hypot(xy[:, 0], xy[:, 1])
    theta = np.arctan(r)
    td, dtd = _theta_d(theta, k)
    small = r < 1e-9
    r_safe = np.where(small, 1.0, r)
    s = np.where(small, 1.0, td / r_safe)
    # ds/dr = (theta_d'(theta) / (1 + r^2) - s) / r; the Jacobian term is xy xy^T / r * ds/dr.
    ds_dr_over_r = np.where(small, 0.0, (dtd / (1.0 + r * r) - s) / (r_safe * r_safe))
    outer = xy[:, :, None] * xy[:, None, :]
    J = s[:, None, None] * np.eye(2) + ds_dr_over_r[:, None, None] * outer
    return s[:, None] * xy, J


def _equidistant_inverse(xy_d: Array, k: tuple[float, ...]) -> Array:
    """Undistorted ``xy`` of equidistant-distorted ``xy_d``: Newton on ``theta_d(theta) = |xy_d|``.

    NaN for rays 90 deg or more off the optical axis.
    """
    rd = np.hypot(xy_d[:, 0], xy_d[:, 1])
    theta = np.minimum(rd, 0.5 * np.pi - 1e-6)
    for _ in range(_UNDISTORT_MAX_ITER):
        td, dtd = _theta_d(theta, k)
        step = (td - rd) / dtd
        theta -= step
        if not np.any(np.abs(step) > _UNDISTORT_TOL):
            break
    scale = np.where(rd < 1e-12, 1.0, np.tan(theta) / np.where(rd < 1e-12, 1.0, rd))
    # Rays at or beyond 90 deg from the axis (fisheyes see them) have no normalized coordinates.
    scale[theta >= 0.5 * np.pi - 1e-6] = np.nan
    return xy_d * scale[:, None]
