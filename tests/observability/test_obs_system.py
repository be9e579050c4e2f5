"""System descriptions: control-affine extraction and clear errors for malformed specifications."""

from __future__ import annotations

from pathlib import Path

import pytest
import sympy as sp

from vinkit.errors import VinkitError
from vinkit.observability import analyze, from_dict, from_sympy, lie_derivative, load_system

UNICYCLE = """\
name: unicycle_gps
state: [x, y, theta]
inputs: {known: [v, omega], unknown: []}
dynamics: {x: "v*cos(theta)", y: "v*sin(theta)", theta: "omega"}
outputs: [x, y]
"""


def _write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "sys.yaml"
    path.write_text(text)
    return path


def test_issue_example_yaml_gives_the_fields_of_eq_2_10(tmp_path):
    system = load_system(_write(tmp_path, UNICYCLE))
    x, y, th = system.state
    v, om = system.known_inputs
    # FnT Sec. 2.3.1: f_0 = 0, f_1 = [cos, sin, 0], f_2 = [0, 0, 1]
    assert system.f0 == (0, 0, 0)
    assert system.input_field(v) == (sp.cos(th), sp.sin(th), 0)
    assert system.input_field(om) == (0, 0, 1)
    assert system.output_names == ("x", "y") and system.name == "unicycle_gps"
    names, fields = zip(*system.fields(), strict=True)
    assert names == ("f0", "f[v]", "f[omega]")
    # FnT Sec. 2.3.2: L^1_1 h_x = cos(theta), L^1_2 h_x = 0
    assert lie_derivative(x, fields, system.state, (1,)) == sp.cos(th)
    assert lie_derivative(x, fields, system.state, (2,)) == 0


def test_parameters_definitions_and_floats_are_exact(tmp_path):
    text = """\
state: [z, w]
inputs: {known: [a]}
parameters: {g: 9.81}
definitions: {acc: "a - g", s: "2.5*z"}
dynamics: {z: w, w: "acc + s^2"}
outputs: {height: z}
"""
    system = load_system(_write(tmp_path, text))
    z, w = system.state
    assert system.f0[1] == sp.Rational(25, 4) * z**2 - sp.Rational(981, 100)
    assert analyze(system).observable


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        (UNICYCLE.replace('"omega"}', '"omega + k"}'), "dynamics.theta: unknown symbol(s) k"),
        (UNICYCLE.replace("outputs: [x, y]", "outputs: [x, v]").replace("unknown: []", "unknown: [v]")
         .replace("known: [v, omega]", "known: [omega]"), "outputs[1] (v): an output cannot depend on the unknown input(s) v"),
        (UNICYCLE.replace(', theta: "omega"}', "}"), "dynamics: dimension mismatch with the state (3 variables): missing theta"),
        (UNICYCLE.replace('"omega"}', '"omega", phi: "1"}'), "dynamics.phi: not a state variable"),
        (UNICYCLE.replace('"v*cos(theta)"', '"v^2*cos(theta)"'), "dynamics.x: not affine in the inputs"),
        (UNICYCLE.replace("theta]", "theta, x]"), "declared twice"),
        (UNICYCLE + "colour: red\n", "unknown key 'colour'"),
        (UNICYCLE.replace('"omega"}', '"omega*("}'), "dynamics.theta: cannot parse"),
        (UNICYCLE.replace("outputs: [x, y]", "outputs: []"), "outputs: at least one output is required"),
        ("state: [x\n", "invalid YAML"),
        (UNICYCLE.replace('"omega"}', '"__import__(\'os\')"}'), "is not an arithmetic expression"),
    ],
)
def test_malformed_yaml_names_the_field_and_line(tmp_path, text, needle):
    path = _write(tmp_path, text)
    with pytest.raises(VinkitError) as err:
        load_system(path)
    assert needle in str(err.value)
    assert str(path) in str(err.value)


def test_error_carries_the_yaml_line(tmp_path):
    path = _write(tmp_path, UNICYCLE.replace('"omega"}', '"omega + k"}'))
    with pytest.raises(VinkitError) as err:
        load_system(path)
    assert err.value.line == 4 and f"{path}:4:" in str(err.value)


def test_unsupported_function_is_rejected_naming_it():
    x, u = sp.symbols("x u")
    for expr, name in ((sp.floor(x), "floor"), (sp.Piecewise((x, x > 0), (0, True)), "Piecewise"),
                       (sp.Function("f")(x), "f")):
        with pytest.raises(VinkitError, match=f"dynamics.x: unsupported function {name} in .*; accepted: exp, log"):
            from_sympy([x], {x: expr * u}, [x + 1], known_inputs=[u])


def test_python_api_errors():
    x, y, u, w = sp.symbols("x y u w")
    with pytest.raises(VinkitError, match="dimension mismatch: 1 expressions for 2 state variables"):
        from_sympy([x, y], [u], [x], known_inputs=[u])
    with pytest.raises(VinkitError, match="dynamics.x: not affine in the inputs: d/du"):
        from_sympy([x], [sp.sin(u)], [x], known_inputs=[u])
    with pytest.raises(VinkitError, match="outputs\\[0\\] \\(h0\\): an output cannot depend on the unknown"):
        from_sympy([x], [w], [x * w], unknown_inputs=[w])
    with pytest.raises(VinkitError, match="expected a mapping"):
        from_dict([1, 2], "inline")
