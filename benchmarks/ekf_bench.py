"""Step time of both EKFs (propagation + bearing update) and of their closed-form initialization.

Run: ``.venv/bin/python benchmarks/ekf_bench.py``. Times are per call, median of repeats; every
ratio is against a baseline measured in the same run: one covariance propagation
``Phi P Phi^T + Q`` of the same size in plain numpy (the floor of any EKF written in numpy).
"""

from __future__ import annotations

import time
import warnings

import numpy as np

from vinkit.estimation.ekf import FullStateEkf, ObservableModeEkf
from vinkit.studies.ekf_scenarios import fnt_scenario, icra_scenario


def _median_time(fn, repeats: int = 5) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def _baseline(dim: int, n: int) -> float:
    rng = np.random.default_rng(0)
    Phi, Q = np.eye(dim) + 0.01 * rng.standard_normal((dim, dim)), 1e-6 * np.eye(dim)
    P = np.eye(dim)

    def run():
        nonlocal P
        for _ in range(n):
            P = Phi @ P @ Phi.T + Q
            P = 0.5 * (P + P.T)

    return _median_time(run) / n


def _filter_times(make, sc, n_steps: int) -> tuple[float, float]:
    """Seconds per propagation and per single-frame update."""
    imu = sc.imu
    ekf = make()

    def prop():
        for k in range(n_steps):
            ekf.propagate(0.01, imu.gyro[k], imu.accel[k])

    t_prop = _median_time(prop) / n_steps
    b = sc.bearings[0]
    seen = np.flatnonzero(np.all(np.isfinite(b), axis=1))

    def upd():
        for _ in range(50):
            ekf.update(seen, b[seen], sc.sigma_bearing)

    return t_prop, _median_time(upd) / 50


def main() -> None:
    warnings.simplefilter("ignore")
    n = 300
    icra, fnt = icra_scenario(0, 4.0), fnt_scenario(0, 4.0)
    rows = []
    for name, sc, make in (
        ("full [r,v,q] (ICRA, 9)", icra,
         lambda: FullStateEkf(icra.truth_state(0), 1e-4 * np.eye(9), icra.noise)),
        ("observable [F,V,m1,m2] (ICRA, 8)", icra,
         lambda: ObservableModeEkf(icra.truth_modes(0), 1e-4 * np.eye(8), icra.noise)),
        ("full biased (FnT 2 features, 17)", fnt,
         lambda: FullStateEkf(fnt.truth_state(0), 1e-4 * np.eye(17), fnt.noise, estimate_bias=True)),
        ("observable (FnT 2 features, 11)", fnt,
         lambda: ObservableModeEkf(fnt.truth_modes(0), 1e-4 * np.eye(11), fnt.noise, P0_chart="south")),
    ):
        ekf = make()
        t_prop, t_upd = _filter_times(make, sc, n)
        base = _baseline(ekf.dim, n)
        rows.append((name, t_prop, t_upd, base))
    print(f"{'filter':<36}{'propagate us':>14}{'update us':>12}{'step us':>10}{'baseline us':>13}{'step/baseline':>15}")
    for name, tp, tu, base in rows:
        step = tp + tu / 10.0  # camera at 10 Hz, IMU at 100 Hz: one update per 10 propagations
        print(f"{name:<36}{1e6 * tp:>14.1f}{1e6 * tu:>12.1f}{1e6 * step:>10.1f}{1e6 * base:>13.2f}{step / base:>15.1f}")
    try:
        from vinkit.estimation.ekf.initialize import (
            full_start_from_closed_form,
            observable_start_from_closed_form,
        )
        from vinkit.studies.ekf_studies import WINDOW_IMAGES, closed_form

        res = closed_form(fnt, WINDOW_IMAGES["fnt"])
        t_cf = _median_time(lambda: closed_form(fnt, WINDOW_IMAGES["fnt"]))
        t_map = _median_time(lambda: full_start_from_closed_form(res, estimate_bias=True))
        t_obs = _median_time(lambda: observable_start_from_closed_form(res))
        base = _baseline(17, 1)
        print(f"closed-form solve (FnT, 7 images, 2 features): {1e3 * t_cf:.2f} ms; mapping to the full "
              f"EKF start {1e3 * t_map:.2f} ms ({t_map / base:.0f}x baseline), to the observable start "
              f"{1e3 * t_obs:.3f} ms")
    except Exception as exc:  # the closed form lives in another package; report, do not hide
        print(f"closed-form initialization not timed: {type(exc).__name__}: {exc}")


if __name__ == "__main__":
    main()
