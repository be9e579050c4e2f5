"""Each catalog entry reproduces the statement of its paper (FnT Ch. 2, ICRA 2011 Sec. III)."""

from __future__ import annotations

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


def test_bearing_2d_rotation_about_the_landmark():
    # own known answer (derivation in the YAML file): the bearing atan2(y, x) - theta with known
    # speed leaves only the rotation about the landmark, w = [-y, x, 1]
    system = load_catalog("bearing-2d")
    x, y, _ = system.state
    res = analyze(system)
    assert res.rank == 2 and len(res.symmetries) == 1 and _parallel(res.symmetries[0], [-y, x, 1])
    assert res.checks == {"range": True, "log_range": True, "relative_heading": True, "x": False, "theta": False}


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


def test_fnt_theorem2_24_states_single_yaw_symmetry():
    system = load_catalog("fnt-thm2")
    res = analyze(system)
    assert res.state_dim == 24 and res.rank == 23
    assert len(res.symmetries) == 1 and _parallel(res.symmetries[0], _yaw(system.state))
    assert all(v for k, v in res.checks.items() if k != "tan_yaw") and not res.checks["tan_yaw"]


def test_fnt_theorem3_step_counts_and_yaw():
    # FnT Sec. 2.6.1.1-2.6.1.8: state dimensions 12, 15, 20, ..., 45 with 3, 5, 8, 13, 19, 25, 31, 37
    # independent usable Lie derivatives; at the last step only the yaw rotation of q remains.
    system = load_catalog("fnt-thm3")
    res = analyze(system)
    assert [len(s.extended_state) for s in res.steps] == [12, 15, 20, 25, 30, 35, 40, 45]
    assert [s.rank for s in res.steps] == [3, 5, 8, 13, 19, 25, 31, 37]
    assert [max(s.usable_orders.values()) for s in res.steps][-1] == 7
    assert len(res.symmetries) == 1 and _parallel(res.symmetries[0], _yaw(system.state))
    assert all(v for k, v in res.checks.items() if k != "tan_yaw") and not res.checks["tan_yaw"]
    # F observable from step 3 on, V from step 5 on (Sec. 2.6.1.3, 2.6.1.5)
    early = analyze(system, max_order=2)
    assert early.checks["F_x"] and early.checks["F_z"] and not early.checks["V_x"]


def test_fnt_theorem4_fully_observable():
    # FnT Sec. 2.6.2: 14, 21, 25 independent functions on states of dimension 23, 24, 25; here the
    # three camera angular rates are measured states as well (+3 states, +3 outputs).
    res = analyze(load_catalog("fnt-thm4"))
    assert res.observable and res.rank == 23
    assert [s.rank - 3 for s in res.steps] == [14, 21, 25]
    assert [len(s.extended_state) - 3 for s in res.steps] == [23, 24, 25]
    assert all(res.checks.values())


def test_fnt_theorem5_internal_symmetry_eq_2_29():
    system = load_catalog("fnt-thm5")
    res = analyze(system)
    s = {str(x): x for x in system.state}
    w_int = [0, 0, 0, s["V_y"], -s["V_x"], 0, -s["q_z"] / 2, s["q_y"] / 2, -s["q_x"] / 2, s["q_t"] / 2, 0,
             s["Y_c"], -s["X_c"], 0, s["qc_z"] / 2, s["qc_y"] / 2, -s["qc_x"] / 2, -s["qc_t"] / 2, 0, 0, 0, 0]
    assert res.symmetry_dim == 1 and len(res.symmetries) == 1
    assert _parallel(res.symmetries[0], [sp.sympify(c) for c in w_int])
    # Sec. 2.6.3.3: 20 + 5 = 25 = dim - 1 usable functions (plus the 3 measured camera rates)
    assert [s.rank - 3 for s in res.steps] == [14, 20, 25]
    for mode in ("F_x", "F_y", "F_z", "Abias_z", "g_x", "g_y", "g_z", "mu", "V_z", "Z_c"):
        assert res.checks[mode], mode
    for mode in ("V_x", "q_t", "X_c", "qc_t"):
        assert not res.checks[mode], mode


def test_fnt_section_2_4_2_quasi_projection_steps():
    # FnT Sec. 2.4.2 on Theorem 2's 24-state system: the 7 functions L^0 h_u, L^0 h_v, L^0 h_q,
    # L^0 h_p, L^1_5 h_u, L^1_6 h_u, L^1_6 h_v are independent; quasi-projecting L^1_0 h_u, L^1_4 h_u
    # (2x17), then L^1_4 h_v, L^1_5 h_v (2x15), then L^1_0 h_v (1x13) adds 2, 2 and 1; on the final
    # 12-dimensional space the gradients of the four components of q^c project to zero (Prop. 2).
    import numpy as np

    from vinkit.observability.lie import LieEvaluator
    from vinkit.observability.rank import QuasiProjector, matmul_mod

    system = load_catalog("fnt-thm2")
    names, fields = zip(*system.fields(), strict=True)
    ev = LieEvaluator(system.state, fields, system.outputs, names, system.output_names)
    point = ev.random_point(np.random.default_rng(7))
    u, v, q, p = range(4)
    batches = [[(u, ()), (v, ()), (q, ()), (p, ()), (u, (5,)), (u, (6,)), (v, (6,))],
               [(u, (0,)), (u, (4,))], [(v, (4,)), (v, (5,))], [(v, (0,))]]
    grads = ev.gradients(point, {s for batch in batches for _, s in batch})
    qp = QuasiProjector(24)
    dims = []
    for batch in batches:
        dims.append(qp.phi.shape[1])
        qp.add(np.stack([grads[s][j] for j, s in batch]))
    assert dims == [24, 17, 15, 13] and qp.phi.shape[1] == 12
    state = [str(s) for s in system.state]
    for comp in ("qc_t", "qc_x", "qc_y", "qc_z"):
        e = np.zeros((1, 24), dtype=np.int64)
        e[0, state.index(comp)] = 1
        assert not matmul_mod(e, qp.phi).any(), comp
    e = np.zeros((1, 24), dtype=np.int64)
    e[0, state.index("q_t")] = 1
    assert matmul_mod(e, qp.phi).any()


def _same_span(ws: list[list[sp.Expr]], refs: list[list[sp.Expr]], state, seed: int = 3) -> bool:
    """The fields ``ws`` and ``refs`` span the same space at a random rational point of ``state``."""
    import random

    rnd = random.Random(seed)
    at = {s: sp.Rational(rnd.randint(-97, 97), rnd.randint(1, 29)) for s in state}
    a = sp.Matrix([[sp.sympify(c).subs(at) for c in w] for w in ws])
    b = sp.Matrix([[sp.sympify(c).subs(at) for c in w] for w in refs])
    return a.rank() == b.rank() == a.col_join(b).rank()


def _vi_fields(system, scale: bool) -> list[list[sp.Expr]]:
    """Global translations, yaw (and the scaling of p, l, p_BC) on the vi-extrinsics states."""
    s = {str(x): x for x in system.state}
    zero = [sp.Integer(0)] * system.n
    names = list(s)

    def field(parts: dict[str, sp.Expr]) -> list[sp.Expr]:
        w = list(zero)
        for k, c in parts.items():
            if k in s:
                w[names.index(k)] = sp.sympify(c)
        return w

    fields = [field({f"p_{a}": 1, f"l_{a}": 1}) for a in "xyz"]
    fields.append(field({"p_x": -s["p_y"], "p_y": s["p_x"], "v_x": -s.get("v_y", 0), "v_y": s.get("v_x", 0),
                         "q_t": -s["q_z"] / 2, "q_x": -s["q_y"] / 2, "q_y": s["q_x"] / 2, "q_z": s["q_t"] / 2,
                         "l_x": -s["l_y"], "l_y": s["l_x"]}))
    if scale:
        fields.append(field({k: s[k] for k in names if k[:2] in ("p_", "l_", "pc")}))
    return fields


def test_vi_extrinsics_general_motion_translation_and_yaw():
    # Mirzaei-Roumeliotis 2008 / Kelly-Sukhatme 2011: with generic A, Omega the extrinsics p_BC, qc
    # are observable; only the global translation (3) and the yaw about gravity (1) are not.
    system = load_catalog("vi-extrinsics")
    res = analyze(system)
    assert res.state_dim == 20 and res.rank == 16 and len(res.symmetries) == 4
    assert _same_span(res.symmetries, _vi_fields(system, scale=False), system.state)
    unobservable = {"tan_yaw", "p_x", "dl_x"}
    assert all(v == (k not in unobservable) for k, v in res.checks.items()), res.checks


def test_vi_extrinsics_pure_rotation_adds_scale():
    # pure rotation about the IMU origin (v = 0, accelerometer = R^T g): a fifth symmetry, the joint
    # scaling of p, l, p_BC; |p_BC| is lost, its direction and qc stay observable.
    system = load_catalog("vi-extrinsics-rotation")
    res = analyze(system)
    assert res.state_dim == 17 and res.rank == 12 and len(res.symmetries) == 5
    assert _same_span(res.symmetries, _vi_fields(system, scale=True), system.state)
    unobservable = {"pc_x", "pc_y", "pc_z", "pc_norm", "dl_z", "range", "tan_yaw", "p_x", "dl_x"}
    assert all(v == (k not in unobservable) for k, v in res.checks.items()), res.checks
