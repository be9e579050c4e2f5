"""Per-sample cost of vinkit's preintegration vs GTSAM's integrateMeasurement loop from Python.

Every number is measured in this run on the same samples (2000 at 200 Hz, random motion); the
printed ratio is ``vinkit time / GTSAM PreintegratedImuMeasurements time`` (target <= 1.0 for
Model 1 with covariance and Jacobians). Usage: ``python benchmarks/preintegration_bench.py [N]``.
"""

from __future__ import annotations

import sys
import time

import gtsam
import numpy as np

from vinkit.imu import MODELS, Preintegrator, preintegrate
from vinkit.sensors import EUROC_IMU_NOISE


def best_of(fn, repeats: int = 5) -> float:
    """Smallest wall time [s] of ``repeats`` calls (after one warm-up call)."""
    fn()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main(n: int = 2000) -> None:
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

    ref = best_of(gtsam_loop(gtsam.PreintegratedImuMeasurements)) / n
    rows = [("gtsam PreintegratedImuMeasurements (Python loop)", ref)]
    rows.append(("gtsam ...Manifold (Python loop)", best_of(gtsam_loop(gtsam.PreintegratedImuMeasurementsManifold)) / n))
    for model in MODELS:
        batch = best_of(lambda m=model: preintegrate(t, gyro, accel, t[0], t[-1], m)) / n

        def incremental(m=model):
            integ = Preintegrator(m)
            for i in range(n):
                integ.integrate(dts[i], gyro[i], accel[i])
            return integ.result()

        rows.append((f"vinkit {model} batch (numba, cov + Jacobians)", batch))
        rows.append((f"vinkit {model} incremental (Python loop)", best_of(incremental, 3) / n))
    print(f"{n} samples; per-sample time and ratio to GTSAM PreintegratedImuMeasurements")
    for name, sec in rows:
        print(f"  {name:<52s} {sec * 1e6:8.2f} us   ratio {sec / ref:5.2f}")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 2000)
