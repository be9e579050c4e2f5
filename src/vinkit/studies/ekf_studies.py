"""The two EKF experiments of the papers, as functions the CLI and scripts call.

* :func:`compare`: ICRA 2011 Sec. VI.C, Fig. 5-6 -- the full-state EKF on ``[r, v, q]`` against
  the EKF on the observable modes ``[F, V, m_1, m_2]``, both from the same start. The drift
  of each filter is the least-squares slope of its error over time in the distance to the feature
  ``|F|``, the speed ``|V|`` and the roll/pitch (the angle between the estimated and true gravity
  directions, which combines both).
* :func:`init_study`: FnT 2013 Sec. 3.4, Fig. 3.2 -- the biased full EKF of Sec. 3.4 started
  either from the closed form or from the truth with a scale and attitude error (biases at zero).

A filter started from the closed form starts at the first image ``T_in`` of its window and fuses
only the images after ``T_fin`` (those before are already in the closed-form covariance).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field

import numpy as np

from vinkit.errors import DegenerateProblemError, VinkitError
from vinkit.estimation.ekf._common import CovarianceError, tangent_basis
from vinkit.estimation.ekf.full import FullState, FullStateEkf
from vinkit.estimation.ekf.initialize import (
    full_prior,
    full_start_from_closed_form,
    observable_prior,
    observable_start_from_closed_form,
)
from vinkit.estimation.ekf.modes import ObservableModes, gravity_direction
from vinkit.estimation.ekf.observable import ObservableModeEkf
from vinkit.geometry import Exp, Log, skew
from vinkit.geometry.so3 import Array
from vinkit.studies.ekf_scenarios import Scenario, scenario

#: Closed-form window: 6 images (ICRA: 1 s at 5 Hz, unique with one feature; FnT Sec. 3.4.1
#: uses the first camera observations of ``[0, 0.6]`` s: 7 images at 10 Hz).
WINDOW_IMAGES = {"icra": 6, "fnt": 7}
#: FnT init study, on the position error relative to the distance to feature 1,
#: ``e(t) = |r_hat - r| / |r - f_1|`` (the random motion carries the body metres away, so an
#: absolute threshold would mean different things in different trials): a run *diverged* if the
#: filter stopped or ends off by more than ``DIVERGED_REL`` (``e(T) > 0.1``), and *converged* if
#: ``e(T) < CONVERGED_REL``; runs in between are neither.
DIVERGED_REL = 0.10
CONVERGED_REL = 0.05


@dataclass
class Track:
    """What a filter estimated at every camera time of a scenario.

    Attributes:
        t: (M,) times [s]; F0: (M, 3) first feature in the body frame; V: (M, 3) body velocity;
        z: (M, 3) up axis in the body frame; r: (M, 3) position in W (full-state EKF only);
        nees: (M,) NEES against the truth; stopped: the error message if the filter stopped
        (rows after it are NaN); rejected: skipped-input counters.
    """

    t: Array
    F0: Array
    V: Array
    z: Array
    r: Array | None
    nees: Array
    stopped: str | None = None
    rejected: dict = field(default_factory=dict)


def run_filter(ekf, sc: Scenario, fuse_after: float = -np.inf) -> Track:
    """Propagate ``ekf`` through ``sc`` from ``t = 0`` and fuse the images after ``fuse_after`` [s].

    The filter must hold the state at ``sc.frame_t[0] = 0``. A :class:`CovarianceError` (or a
    degenerate chart with ``chart="m"``) stops the run; the rest of the track is NaN.
    """
    imu = sc.imu
    kf = np.searchsorted(imu.t, sc.frame_t - 1e-9)
    if np.any(np.abs(imu.t[np.minimum(kf, len(imu.t) - 1)] - sc.frame_t) > 1e-9):
        raise VinkitError("camera times must lie on the IMU sample grid", source="scenario.frame_t")
    M = len(sc.frame_t)
    full = isinstance(ekf, FullStateEkf)
    tr = Track(sc.frame_t.copy(), np.full((M, 3), np.nan), np.full((M, 3), np.nan),
               np.full((M, 3), np.nan), np.full((M, 3), np.nan) if full else None, np.full(M, np.nan))

    def record(j: int) -> None:
        m = ekf.observable_modes()
        tr.F0[j], tr.V[j], tr.z[j] = m.F[0], m.V, m.z
        if full:
            tr.r[j] = ekf.x.r
        tr.nees[j] = ekf.nees(sc.truth_state(j) if full else sc.truth_modes(j))

    try:
        record(0)
        for j in range(1, M):
            for k in range(kf[j - 1], kf[j]):
                ekf.propagate(imu.t[k + 1] - imu.t[k], imu.gyro[k], imu.accel[k])
            if sc.frame_t[j] > fuse_after + 1e-9:
                seen = np.all(np.isfinite(sc.bearings[j]), axis=1)
                ekf.update(np.flatnonzero(seen), sc.bearings[j][seen], sc.sigma_bearing)
            record(j)
    except (CovarianceError, DegenerateProblemError) as exc:
        tr.stopped = str(exc)
    tr.rejected = dict(ekf.rejected)
    return tr


def errors(tr: Track, sc: Scenario) -> dict[str, Array]:
    """Absolute errors over time: distance to feature 1 [m] (and relative to it), speed [m/s],
    roll/pitch [deg], position [m] (full-state EKF only)."""
    F_true = np.einsum("mji,mj->mi", sc.R_WB, sc.features[0] - sc.p_W)
    V_true = np.einsum("mji,mj->mi", sc.R_WB, sc.v_W)
    z_true = sc.R_WB[:, 2, :]
    # atan2 keeps full precision for tiny angles (arccos of the dot product would not).
    ang = np.arctan2(np.linalg.norm(np.cross(tr.z, z_true), axis=1), np.sum(tr.z * z_true, axis=1))
    d_true = np.linalg.norm(F_true, axis=1)
    out = {
        "dist": np.abs(np.linalg.norm(tr.F0, axis=1) - d_true),
        "dist_rel": np.abs(np.linalg.norm(tr.F0, axis=1) - d_true) / d_true,
        "speed": np.abs(np.linalg.norm(tr.V, axis=1) - np.linalg.norm(V_true, axis=1)),
        "roll_pitch_deg": np.degrees(ang),
    }
    if tr.r is not None:
        out["position"] = np.linalg.norm(tr.r - sc.p_W, axis=1)
    return out


def slope(t: Array, e: Array) -> float:
    """Least-squares slope of ``e`` over ``t`` (finite samples only; NaN if fewer than 2)."""
    ok = np.isfinite(e)
    if ok.sum() < 2:
        return float("nan")
    return float(np.polyfit(t[ok], e[ok], 1)[0])


def _finite_mean(x: Array) -> float:
    x = x[np.isfinite(x)]
    return float(x.mean()) if x.size else float("nan")


def drift_metrics(tr: Track, sc: Scenario) -> dict[str, float]:
    """Slopes of the error over time and the final distance error (the keys of ``ekf compare``)."""
    e = errors(tr, sc)
    return {
        "dist_err_slope_m_per_s": slope(tr.t, e["dist"]),
        "final_dist_err_m": float(e["dist"][-1]),
        "roll_pitch_err_slope_deg_per_s": slope(tr.t, e["roll_pitch_deg"]),
        "speed_err_slope_m_per_s": slope(tr.t, e["speed"]),
        "rel_dist_err_slope_pct_per_s": 100.0 * slope(tr.t, e["dist_rel"]),
    }


def closed_form(sc: Scenario, n_images: int, estimate_gyro_bias: bool = False):
    """Closed-form solution (``vinkit.init``) on the first ``n_images`` images of ``sc``."""
    from vinkit.init import ClosedFormSolver

    solver = ClosedFormSolver(gravity=sc.gravity, bearing_sigma=sc.sigma_bearing,
                              estimate_gyro_bias=estimate_gyro_bias)
    b = sc.bearings[:n_images]
    if not np.all(np.isfinite(b)):
        raise DegenerateProblemError("a feature is not visible in the closed-form window")
    return solver.solve(sc.imu.t, sc.imu.gyro, sc.imu.accel, sc.frame_t[:n_images], b)


def _yaw(R: Array) -> float:
    return float(np.arctan2(R[1, 0], R[0, 0]))


def bound_errors(sc: Scenario, P0: Array) -> dict[str, Array]:
    """Posterior Cramer-Rao bound of the errors of :func:`errors` over the frames of ``sc``.

    The Riccati recursion of the full-state EKF with every Jacobian taken at the *truth* (the
    filter is reset onto the true state before each camera update), from the start covariance
    ``P0``: the information-form bound of Tichavsky et al. (1998) for additive Gaussian noise,
    linearized. No filter that uses these measurements, whatever its state (full or observable
    modes), can have smaller expected errors. Returns the expected absolute errors
    ``sqrt(2/pi) sigma`` of the distance to feature 1 [m] and the speed [m/s] and the expected
    tilt error [deg] (mean norm of its 2-D Gaussian), per frame.
    """
    from vinkit.init.bounds import mean_norm

    ekf = FullStateEkf(sc.truth_state(0), P0, sc.noise, gravity=sc.gravity)
    imu = sc.imu
    kf = np.searchsorted(imu.t, sc.frame_t - 1e-9)
    M = len(sc.frame_t)
    out = {"dist": np.full(M, np.nan), "speed": np.full(M, np.nan), "roll_pitch_deg": np.full(M, np.nan)}
    mean_abs = np.sqrt(2.0 / np.pi)

    def record(j: int) -> None:
        x, P = ekf.x, ekf.P
        F, H = ekf.measurement(0)
        g_d = (F / np.linalg.norm(F)) @ H
        V = x.R.T @ x.v
        g_v = np.zeros(ekf.dim)
        g_v[3:6] = (V / np.linalg.norm(V)) @ x.R.T
        g_v[6:9] = (V / np.linalg.norm(V)) @ skew(V)
        z = x.R.T @ np.array([0.0, 0.0, 1.0])
        M_t = tangent_basis(z).T @ skew(z)  # tilt of z_B = R^T e_3 under R Exp(dtheta)
        out["dist"][j] = mean_abs * np.sqrt(g_d @ P @ g_d)
        out["speed"][j] = mean_abs * np.sqrt(g_v @ P @ g_v)
        out["roll_pitch_deg"][j] = np.degrees(mean_norm(M_t @ P[6:9, 6:9] @ M_t.T))

    record(0)
    for j in range(1, M):
        for k in range(kf[j - 1], kf[j]):
            ekf.propagate(imu.t[k + 1] - imu.t[k], imu.gyro[k], imu.accel[k])
        ekf.x = sc.truth_state(j)
        seen = np.all(np.isfinite(sc.bearings[j]), axis=1)
        ekf.update(np.flatnonzero(seen), sc.bearings[j][seen], sc.sigma_bearing)
        ekf.x = sc.truth_state(j)
        record(j)
    return out


@dataclass
class CompareTrial:
    """One trial of :func:`compare`: the scenario, both tracks and the bound of :func:`bound_errors`."""

    scenario: Scenario
    full: Track
    observable: Track
    bound: dict[str, Array] | None = None


#: ``init="prior"`` of :func:`compare`: start errors with the closed-form accuracy that ICRA
#: Sec. VI.B reports (mean errors 3.2 % distance, 2.8 % speed, 0.18 / 0.22 deg roll / pitch), used
#: as standard deviations; the unobservable yaw of the full state is the true one (std 1e-3 rad).
ICRA_PRIOR = {"dist": 0.032, "speed": 0.028, "tilt_rad": float(np.deg2rad(0.2)), "yaw_rad": 1e-3}


def _prior_starts(sc: Scenario, rng: np.random.Generator):
    """Both filters from the same start, drawn around the truth with the ``ICRA_PRIOR`` accuracy."""
    truth = sc.truth_state(0)
    d = float(np.linalg.norm(truth.r - sc.features[0]))
    sv = max(ICRA_PRIOR["speed"] * float(np.linalg.norm(truth.v)), 0.01)
    sd = ICRA_PRIOR["dist"] * d
    fs = full_prior(truth, sd, sv, ICRA_PRIOR["tilt_rad"], ICRA_PRIOR["yaw_rad"], sigma_f=sd)
    x0 = FullStateEkf(fs.x0, fs.P0, sc.noise).inject(np.linalg.cholesky(fs.P0) @ rng.standard_normal(len(fs.P0)))
    fs.x0 = x0
    m0 = ObservableModes(F=(x0.features - x0.r) @ x0.R, V=x0.R.T @ x0.v, z=gravity_direction(x0.R))
    sigma_F = sd * np.sqrt(1.0 + 2.0 * (np.arange(len(sc.features)) > 0))  # r and f_i both uncertain
    os_ = observable_prior(m0, sigma_F, sv, ICRA_PRIOR["tilt_rad"])
    return fs, os_


def compare_trial(protocol: str, seed: int, duration: float | None = None, init: str = "prior") -> CompareTrial:
    """One ICRA Fig. 5-6 run: both filters on the same scenario and from the same start.

    ``init="prior"``: start drawn around the truth with :data:`ICRA_PRIOR`, all images fused.
    ``init="closed-form"``: both from :mod:`vinkit.init` on the first ``WINDOW_IMAGES`` images,
    fusing only the later ones; the full state's unobservable yaw is set to the true one (std
    ``1e-3`` rad) so that its trajectory can be drawn with the truth (Fig. 5).
    """
    sc = scenario(protocol, seed, duration)
    if init == "prior":
        fs, os_ = _prior_starts(sc, np.random.default_rng([seed, 11]))
        t_fuse = -np.inf
    elif init == "closed-form":
        n_img = WINDOW_IMAGES[protocol]
        res = closed_form(sc, n_img)
        t_fuse = sc.frame_t[n_img - 1]
        fs = full_start_from_closed_form(res, yaw=_yaw(sc.R_WB[0]))
        os_ = observable_start_from_closed_form(res)
    else:
        raise VinkitError(f"init must be 'prior' or 'closed-form', got {init!r}", source="--init")
    full = FullStateEkf(fs.x0, fs.P0, sc.noise, gravity=sc.gravity)
    obs = ObservableModeEkf(os_.modes, os_.P0, sc.noise, gravity=sc.gravity, P0_chart=os_.P0_chart)
    bound = bound_errors(sc, fs.P0) if init == "prior" else None
    return CompareTrial(sc, run_filter(full, sc, t_fuse), run_filter(obs, sc, t_fuse), bound)


def compare(protocol: str = "icra", trials: int = 10, seed: int = 0, duration: float | None = None,
            init: str = "prior", quiet: bool = True) -> tuple[dict, list[CompareTrial], dict]:
    """ICRA Sec. VI.C over ``trials`` runs: mean metrics per filter, the trials, and run counts.

    Returns ``(summary, trials, info)``: ``summary`` has the keys of ``vinkit ekf compare --json``
    (means over the trials that ran; ``speed_err_slope_m_per_s`` is in ``info``) and, for
    ``init="prior"``, ``cramer_rao_bound`` with the same keys (:func:`bound_errors`: what no
    filter can beat); ``info`` the number of trials whose closed form failed and the
    skipped-input counters.
    """
    from vinkit.progress import progress

    runs, failed = [], 0
    for i in progress(range(trials), total=trials, desc=f"ekf compare ({protocol})", quiet=quiet):
        try:
            runs.append(compare_trial(protocol, seed + i, duration, init))
        except VinkitError:  # no closed-form solution, or its covariance is unusable
            failed += 1
    if not runs:
        raise DegenerateProblemError(f"no trial could be started: the closed form failed in all {trials}")
    keys = ("dist_err_slope_m_per_s", "final_dist_err_m", "roll_pitch_err_slope_deg_per_s")
    summary, info = {}, {"trials": len(runs), "closed_form_failed": failed}
    for name, attr in (("observable_ekf", "observable"), ("full_ekf", "full")):
        m = [drift_metrics(getattr(r, attr), r.scenario) for r in runs]
        summary[name] = {k: _finite_mean(np.array([x[k] for x in m])) for k in keys}
        info[name] = {
            "speed_err_slope_m_per_s": _finite_mean(np.array([x["speed_err_slope_m_per_s"] for x in m])),
            "rel_dist_err_slope_pct_per_s": _finite_mean(np.array([x["rel_dist_err_slope_pct_per_s"] for x in m])),
            "stopped": sum(getattr(r, attr).stopped is not None for r in runs),
            "mean_nees": _finite_mean(np.concatenate([getattr(r, attr).nees for r in runs])),
        }
    bounded = [r for r in runs if r.bound is not None]
    if bounded:
        t = bounded[0].scenario.frame_t
        summary["cramer_rao_bound"] = {
            "dist_err_slope_m_per_s": _finite_mean(np.array([slope(t, r.bound["dist"]) for r in bounded])),
            "final_dist_err_m": _finite_mean(np.array([r.bound["dist"][-1] for r in bounded])),
            "roll_pitch_err_slope_deg_per_s": _finite_mean(
                np.array([slope(t, r.bound["roll_pitch_deg"]) for r in bounded])),
            "speed_err_slope_m_per_s": _finite_mean(np.array([slope(t, r.bound["speed"]) for r in bounded])),
        }
    return summary, runs, info


# -- FnT Sec. 3.4 -------------------------------------------------------------------------------


def perturbed_start(x: FullState, scale_error: float, attitude_error: float) -> FullState:
    """Truth with every length scaled by ``1 + scale_error`` and ``attitude_error`` [rad] added to
    roll, pitch and yaw (FnT Fig. 3.2), biases at zero."""
    R = x.R
    rpy = np.array([np.arctan2(R[2, 1], R[2, 2]), np.arcsin(np.clip(-R[2, 0], -1, 1)), np.arctan2(R[1, 0], R[0, 0])])
    rpy += attitude_error
    R_err = Exp([0, 0, rpy[2]]) @ Exp([0, rpy[1], 0]) @ Exp([rpy[0], 0, 0])
    k = 1.0 + scale_error
    return FullState(r=k * x.r, v=k * x.v, R=R_err, features=k * x.features)


def perturbed_covariance(x: FullState, scale_error: float, attitude_error: float, dim: int = 17) -> Array:
    """Diagonal prior that matches the injected errors (std = the error), biases 0.01 m/s^2 and 0.1 deg/s."""
    s = max(scale_error, 0.01)
    a = max(attitude_error, np.deg2rad(0.1))
    d = np.concatenate([
        np.maximum(s * np.abs(x.r), 0.01), np.maximum(s * np.abs(x.v), 0.01), np.full(3, a),
        np.maximum(s * np.abs(x.features[1, [0, 2]]), 0.01), np.full(3, 0.01), np.full(3, np.deg2rad(0.1)),
        np.maximum(s * np.abs(x.features[2:].ravel()), 0.01),
    ])
    return np.diag(d[:dim] ** 2)


def _relative_position_error(tr: Track, sc: Scenario) -> tuple[float, float]:
    """``(e(0), e(T))`` of :data:`DIVERGED_REL`; ``e(T) = inf`` when the filter stopped."""
    e = np.linalg.norm(tr.r - sc.p_W, axis=1) / np.linalg.norm(sc.p_W - sc.features[0], axis=1)
    return float(e[0]), float("inf") if tr.stopped is not None else float(e[-1])


@dataclass
class InitTrial:
    """One trial of :func:`init_study`.

    Attributes:
        errors: relative position errors ``(e(0), e(T))`` (:data:`DIVERGED_REL`) per perturbed
            case ``(scale_error, attitude_deg)``; ``e(T) = inf`` when the filter stopped.
        closed_form_final_error: ``e(T)`` of the closed-form start (``inf`` when the closed form
            gave no usable start: no solution or a non-finite covariance).
        scale_pct, attitude_deg: errors of the closed-form start (NaN without one): largest
            feature-range ratio error [%] and rotation error of the initial ``R_WB`` [deg].
        closed_form_error: why the closed form gave no start, else None.
    """

    errors: dict[tuple[float, float], tuple[float, float]]
    closed_form_final_error: float = float("inf")
    scale_pct: float = float("nan")
    attitude_deg: float = float("nan")
    closed_form_error: str | None = None
    tracks: dict = field(default_factory=dict)
    scenario: Scenario | None = None


def _closed_form_run(sc: Scenario, n_img: int, out: InitTrial, keep: bool) -> None:
    """Run the biased full EKF from the closed form (FnT Sec. 3.4) and store its errors in ``out``."""
    try:
        res = closed_form(sc, n_img)
        fs = full_start_from_closed_form(res, estimate_bias=True)
        cf = FullStateEkf(fs.x0, fs.P0, sc.noise, gravity=sc.gravity, estimate_bias=True)
    except VinkitError as exc:  # no solution, or a covariance that is not finite / not PD
        out.closed_form_error = str(exc)
        return
    truth0 = sc.truth_state(0)
    scale = np.linalg.norm(res.features, axis=1) / np.linalg.norm(sc.features - sc.p_W[0], axis=1)
    out.scale_pct = float(100 * np.max(np.abs(scale - 1)))
    out.attitude_deg = float(np.degrees(np.linalg.norm(Log(fs.x0.R.T @ truth0.R))))
    tr = run_filter(cf, sc, sc.frame_t[n_img - 1])
    out.closed_form_final_error = _relative_position_error(tr, sc)[1]
    if keep:
        out.tracks["closed_form"] = tr


def init_trial(seed: int, cases: list[tuple[float, float]], duration: float = 10.0,
               keep_tracks: bool = False, window_images: int | None = None) -> InitTrial:
    """One FnT Sec. 3.4 run: the biased full EKF from the closed form and from each perturbed start."""
    sc = scenario("fnt", seed, duration)
    out = InitTrial({}, scenario=sc if keep_tracks else None)
    _closed_form_run(sc, window_images or WINDOW_IMAGES["fnt"], out, keep_tracks)
    truth0 = sc.truth_state(0)
    if keep_tracks:
        dr = FullStateEkf(FullState(truth0.r, truth0.v, truth0.R, truth0.features), np.eye(17) * 1e-6,
                          sc.noise, gravity=sc.gravity, estimate_bias=True)
        out.tracks["imu_only"] = run_filter(dr, sc, fuse_after=np.inf)
    for s, a in cases:
        x0 = perturbed_start(truth0, s, np.deg2rad(a))
        ekf = FullStateEkf(x0, perturbed_covariance(truth0, s, np.deg2rad(a), 17), sc.noise,
                           gravity=sc.gravity, estimate_bias=True)
        tr = run_filter(ekf, sc)
        out.errors[(s, a)] = _relative_position_error(tr, sc)
        if keep_tracks:
            out.tracks[(s, a)] = tr
    return out


def init_cases(scale_errors: list[float], attitude_errors_deg: list[float]) -> list[tuple[float, float]]:
    """Each scale error alone, each attitude error alone and every combination (FnT Fig. 3.2 a-d)."""
    grid = itertools.product([0.0, *scale_errors], [0.0, *attitude_errors_deg])
    return sorted({(float(s), float(a)) for s, a in grid if (s, a) != (0.0, 0.0)})


def init_study(scale_errors: list[float], attitude_errors_deg: list[float], trials: int = 100, seed: int = 0,
               duration: float = 10.0, window_images: int | None = None,
               quiet: bool = True) -> tuple[dict, list[InitTrial], dict]:
    """FnT Sec. 3.4 over ``trials`` runs; returns ``(summary, trials, info)``.

    ``summary`` has the keys of ``vinkit ekf init-study --json``: ``diverged_fraction_full`` and
    ``converged_fraction_closed_form`` follow :data:`DIVERGED_REL` / :data:`CONVERGED_REL` (a
    closed form without a usable start counts as not converged); the closed-form initial errors
    are the largest over the trials that had a start.
    """
    from vinkit.progress import progress

    cases = init_cases(scale_errors, attitude_errors_deg)
    runs = [init_trial(seed + i, cases, duration, keep_tracks=(i == 0), window_images=window_images)
            for i in progress(range(trials), total=trials, desc="ekf init-study", quiet=quiet)]
    conv_cf = float(np.mean([r.closed_form_final_error < CONVERGED_REL for r in runs]))

    def diverged(e: tuple[float, float]) -> bool:
        return e[1] > DIVERGED_REL

    with_start = [r for r in runs if r.closed_form_error is None]
    summary = {
        "cases": [
            {
                "scale_error": s,
                "attitude_error_deg": a,
                "diverged_fraction_full": float(np.mean([diverged(r.errors[(s, a)]) for r in runs])),
                "converged_fraction_closed_form": conv_cf,
            }
            for s, a in cases
        ],
        "closed_form_initial_error": {
            "scale_pct_max": float(max((r.scale_pct for r in with_start), default=float("nan"))),
            "attitude_deg_max": float(max((r.attitude_deg for r in with_start), default=float("nan"))),
        },
    }
    info = {
        "trials": len(runs),
        "closed_form_failed": len(runs) - len(with_start),
        "closed_form_scale_pct_median": float(np.median([r.scale_pct for r in with_start])) if with_start else float("nan"),
        "closed_form_attitude_deg_median": float(np.median([r.attitude_deg for r in with_start])) if with_start else float("nan"),
        "median_final_rel_error": {f"{s},{a}": float(np.median([r.errors[(s, a)][1] for r in runs]))
                                   for s, a in cases},
        "converged_fraction_full": {f"{s},{a}": float(np.mean([r.errors[(s, a)][1] < CONVERGED_REL for r in runs]))
                                    for s, a in cases},
        "closed_form_median_final_rel_error": float(np.median([r.closed_form_final_error for r in runs])),
    }
    return summary, runs, info
