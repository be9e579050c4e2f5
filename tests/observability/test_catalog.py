"""Each catalog entry reproduces the statement of its paper (FnT Ch. 2, ICRA 2011 Sec. III)."""

from __future__ import annotations

import pytest
import sympy as sp

from vinkit.observability import analyze, load_catalog


def _parallel(w: list[sp.Expr], ref: list[sp.Expr]) -> bool:
    """``w`` equals ``ref`` up to a nonzero scalar factor (all 2x2 minors vanish, ``w != 0``)."""
    if all(sp.expand(c) == 0 for c in w):
        return False
    return all(sp.expand(w[i] * ref[j] - w[j] * ref[i]) == 0 for i in range(len(w)) for j in range(i + 1, len(w)))


def test_unicycle_gps_is_observable_at_first_order():
    # FnT Sec. 2.3.2: grad(x), grad(y) and grad(L^1_1 h_x = cos theta) span the state.
    res = analyze(load_catalog("unicycle-gps"))
    assert res.observable and res.rank == 3 and res.symmetries == []
    assert res.steps[-1].independent == ["L^0 h_x", "L^0 h_y", "L^1_{1} h_x"]


def test_unicycle_gps_unknown_speed_extended_state():
    # FnT Sec. 2.5.2: with v in the state, L^0 h_x, L^0 h_y, L^1_0 h_x, L^1_0 h_y span [x, y, theta, v].
    res = analyze(load_catalog("unicycle-gps-unknown-v"))
    assert res.observable and res.sufficient_only
    first, last = res.steps[0], res.steps[-1]
    assert first.rank == 2 and first.usable_orders == {"h_x": 0, "h_y": 0}
    assert last.extended_state == ["x", "y", "theta", "v"]
    assert last.independent == ["L^0 h_x", "L^0 h_y", "L^1_{0} h_x", "L^1_{0} h_y"]


def test_icra2011_single_yaw_symmetry_and_observable_modes():
    system = load_catalog("icra2011")
    res = analyze(system)
    assert res.state_dim == 10 and res.rank == 9 and not res.observable
    rx, ry, rz, vx, vy, vz, qt, qx, qy, qz = system.state
    eq4 = [-2 * ry, 2 * rx, 0, -2 * vy, 2 * vx, 0, -qz, -qy, qx, qt]
    assert len(res.symmetries) == 1 and _parallel(res.symmetries[0], eq4)
    for mode in ("norm_r", "F_x", "F_y", "F_z", "V_x", "V_y", "V_z", "Q_r", "Q_p", "m_1", "m_2"):
        assert res.checks[mode], mode
    assert not res.checks["tan_yaw"] and not res.checks["r_x"]
    assert res.failure_probability < 1e-9


def _yaw(state, q_names=("q_t", "q_x", "q_y", "q_z")) -> list[sp.Expr]:
    """w_s^Rotz of FnT eq. 2.12 embedded in ``state``: ``[-q_z, -q_y, q_x, q_t]`` on q, zero elsewhere."""
    names = [str(s) for s in state]
    qt, qx, qy, qz = (state[names.index(n)] for n in q_names)
    w = [sp.Integer(0)] * len(state)
    for n, c in zip(q_names, (-qz, -qy, qx, qt), strict=True):
        w[names.index(n)] = c
    return w


def test_fnt_theorem1_only_yaw():
    system = load_catalog("fnt-thm1")
    res = analyze(system)
    assert res.state_dim == 17 and res.rank == 16
    rx, ry, rz, vx, vy, vz = system.state[:6]
    expected = [-2 * ry, 2 * rx, 0, -2 * vy, 2 * vx, 0] + _yaw(system.state)[6:]
    assert len(res.symmetries) == 1 and _parallel(res.symmetries[0], expected)
    assert all(v for k, v in res.checks.items() if k != "tan_yaw") and not res.checks["tan_yaw"]


@pytest.mark.slow
def test_fnt_theorem2_24_states_single_yaw_symmetry():
    system = load_catalog("fnt-thm2")
    res = analyze(system)
    assert res.state_dim == 24 and res.rank == 23
    assert len(res.symmetries) == 1 and _parallel(res.symmetries[0], _yaw(system.state))
    assert all(v for k, v in res.checks.items() if k != "tan_yaw") and not res.checks["tan_yaw"]
