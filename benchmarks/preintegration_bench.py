"""Per-sample cost of vinkit's preintegration vs GTSAM's integrateMeasurement loop from Python.

Every number is measured in this run on the same samples (N at 200 Hz, random motion); the
printed ratio is ``vinkit time / GTSAM PreintegratedImuMeasurements time`` (target <= 1.0 for
Model 1 with covariance and Jacobians); "kernel only" is the numba loop alone, so its gap to
"cpi1 batch" is the Python front end. The contenders run interleaved, ``ROUNDS`` times, and
each keeps its fastest round, so that load from other processes affects all of them alike.
Usage: ``python benchmarks/preintegration_bench.py [N] [ROUNDS]``.
"""

from __future__ import annotations

import sys
import time

import gtsam
import numpy as np

from vinkit.imu import MODELS, Preintegrator, preintegrate, window_segments
from vinkit.imu.kernel import MODEL_IDS, integrate_segments, new_state, new_workspace
from vinkit.sensors import EUROC_IMU_NOISE


def best_times(contenders: dict, rounds: int) -> dict:
    """Fastest wall time [s] of each callable over ``rounds`` interleaved rounds (after a warm-up)."""
    for fn in contenders.values():
        fn()
    best = dict.fromkeys(contenders, float("inf"))
    for _ in range(rounds):
        for name, fn in contenders.items():
            t0 = time.perf_counter()
            fn()
            best[name] = min(best[name], time.perf_counter() - t0)
    return best


def main(n: int = 2000, rounds: int = 15) -> None:
    rng = np.random.default_rng(0)
    t = 0.005 * np.arange(n + 1)
    gyro = rng.normal(0.0, 1.0, (n + 1, 3))
    accel = rng.normal(0.0, 2.0, (n + 1, 3)) + [0.0, 0.0, 9.81]
    dts = np.diff(t)

    params = gtsam.PreintegrationParams.MakeSharedU(9.81)
    params.setGyroscopeCovariance(EUROC_IMU_NOISE.sigma_g**2 * np.eye(3))
    params.setAccelerometerCovariance(EUROC_IMU_NOISE.sigma_a**2 * np.eye(3))
    params.setIntegrationCovariance(1e-8 * np.eye(3))

    def gtsam_loop(cls):
        def run():
            pim = cls(params, gtsam.imuBias.ConstantBias())
            for i in range(n):
                pim.integrateMeasurement(accel[i], gyro[i], dts[i])
            return pim.preintMeasCov()

        return run

    contenders = {
        "gtsam PreintegratedImuMeasurements (Python loop)": gtsam_loop(gtsam.PreintegratedImuMeasurements),
        "gtsam ...Manifold (Python loop)": gtsam_loop(gtsam.PreintegratedImuMeasurementsManifold),
    }
    segments = window_segments(t, gyro, accel, t[0], t[-1])
    noise = EUROC_IMU_NOISE
    sig2 = np.array([noise.sigma_g, noise.sigma_a, noise.sigma_bg, noise.sigma_ba]) ** 2

    def kernel_only():  # the numba loop without the Python front end (checks, result)
        alpha, beta, M = new_state()
        z = np.zeros(3)
        integrate_segments(MODEL_IDS["cpi1"], *segments, z, z, z, sig2, alpha, beta, M, *new_workspace(M))

    contenders["vinkit cpi1 kernel only (integrate_segments)"] = kernel_only
    for model in MODELS:

        def incremental(m=model):
            integ = Preintegrator(m)
            for i in range(n):
                integ.integrate(dts[i], gyro[i], accel[i])
            return integ.result()

        contenders[f"vinkit {model} batch (numba, cov + Jacobians)"] = (
            lambda m=model: preintegrate(t, gyro, accel, t[0], t[-1], m)
        )
        contenders[f"vinkit {model} incremental (Python loop)"] = incremental
    best = best_times(contenders, rounds)
    ref = best["gtsam PreintegratedImuMeasurements (Python loop)"]
    print(f"{n} samples, best of {rounds} interleaved rounds; per-sample time, ratio to GTSAM")
    for name, sec in best.items():
        print(f"  {name:<52s} {sec / n * 1e6:8.2f} us   ratio {sec / ref:5.2f}")


if __name__ == "__main__":
    main(*(int(a) for a in sys.argv[1:3]))
