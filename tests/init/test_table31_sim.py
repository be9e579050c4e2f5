"""FnT Table 3.1 rows through the whole pipeline: the simulator's analytic trajectories, its IMU
simulation (noise-free), vinkit.imu preintegration (CPI Model 1 is exact for these motions:
constant body rate and constant body-frame specific force) and the classifier."""

from __future__ import annotations

import numpy as np
import pytest

from vinkit.init import ClosedFormSolver, InfiniteSolutionsError


def _problem(traj, n_images, n_features, seed=0, duration=2.0):
    from vinkit.sim import simulate_imu

    imu, _, _ = simulate_imu(traj, 200.0, None)
    t_images = np.linspace(0.5, 0.5 + duration, n_images)
    st = traj.state(t_images)
    rng = np.random.default_rng(seed)
    f_W = st.p_W[0] + rng.uniform(-4.0, 4.0, (n_features, 3))
    P = np.einsum("jba,jib->jia", st.R_WB, f_W[None] - st.p_W[:, None])
    R0 = st.R_WB[0]
    truth = {"V": R0.T @ st.v_W[0], "G": R0.T @ np.array([0.0, 0.0, -9.81]), "F": (f_W - st.p_W[0]) @ R0}
    return imu, t_images, P, truth


def _err(sol, truth):
    return max(np.abs(sol.V - truth["V"]).max(), np.abs(sol.G - truth["G"]).max(),
               np.abs(sol.features - truth["F"]).max())


@pytest.mark.parametrize("n_i,n_f", [(5, 1), (4, 2), (8, 4)])
def test_circle_unique_rows_exact(n_i, n_f):
    from vinkit.sim import circle

    imu, t_images, P, truth = _problem(circle(duration=4.0, radius=2.0, period=5.0), n_i, n_f, seed=n_i)
    res = ClosedFormSolver(refine=False).solve(imu.t, imu.gyro, imu.accel, t_images, P)
    assert res.solvability == "unique", res.explanation
    assert _err(res, truth) < 1e-9


@pytest.mark.parametrize("n_i,n_f", [(4, 1), (3, 2), (6, 3)])
def test_two_solution_rows(n_i, n_f):
    # Constant acceleration with a vertical part: on the horizontal circle the null direction
    # (the centripetal acceleration) is orthogonal to G and the two solutions of Thm. 6 merge.
    from vinkit.sim import constant_acceleration

    traj = constant_acceleration(duration=4.0, acceleration=(0.4, -0.3, 0.5), v0=(0.3, 0.1, 0.0))
    imu, t_images, P, truth = _problem(traj, n_i, n_f, seed=1)
    res = ClosedFormSolver(refine=False).solve(imu.t, imu.gyro, imu.accel, t_images, P)
    assert res.solvability == "two", res.explanation
    errors = sorted(_err(s, truth) for s in res.solutions)
    assert errors[0] < 1e-8 and errors[1] > 1e-2


@pytest.mark.parametrize("n_i,n_f", [(6, 3), (12, 1)])
def test_constant_velocity_is_infinite(n_i, n_f):
    from vinkit.sim import constant_velocity

    imu, t_images, P, _ = _problem(constant_velocity(duration=4.0, velocity=(0.5, 0.2, -0.1)), n_i, n_f)
    with pytest.raises(InfiniteSolutionsError, match="constant velocity"):
        ClosedFormSolver().solve(imu.t, imu.gyro, imu.accel, t_images, P)
