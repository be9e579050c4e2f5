"""``vinkit preintegrate``: JSON output equals the library call; bad input exits 2."""

from __future__ import annotations

import json
from decimal import Decimal

import numpy as np
import pytest

from vinkit.cli.main import main
from vinkit.datasets import ImuData, read_imu_csv, write_imu_csv
from vinkit.geometry import quat_to_rot
from vinkit.imu import preintegrate

ORIGIN_NS = 1_403_715_273_262_142_976


@pytest.fixture()
def imu_csv(tmp_path):
    rng = np.random.default_rng(0)
    n = 100
    t = 0.005 * np.arange(n)
    imu = ImuData(t, rng.normal(0, 0.5, (n, 3)), rng.normal(0, 1, (n, 3)) + [0, 0, 9.81], ORIGIN_NS)
    path = tmp_path / "data.csv"
    write_imu_csv(path, imu)
    return path


def _abs(t_rel: float) -> str:
    return str(Decimal(ORIGIN_NS) / 10**9 + Decimal(repr(t_rel)))


@pytest.mark.parametrize("model", ["cpi1", "cpi2", "discrete"])
def test_json_matches_library(imu_csv, capsys, model: str) -> None:
    q = [0.9, 0.1, -0.2, 0.3]
    argv = ["preintegrate", str(imu_csv), "--t0", _abs(0.0123), "--t1", _abs(0.3321), "--model", model,
            "--bg", "0.01,0,-0.02", "--ba", "0.1,0.2,0.3", "--json"]
    if model == "cpi2":
        argv += ["--q-lin", ",".join(map(str, q))]
    assert main(argv) == 0
    out = json.loads(capsys.readouterr().out)
    imu = read_imu_csv(imu_csv)
    ref = preintegrate(imu.t, imu.gyro, imu.accel, 0.0123, 0.3321, model, [0.01, 0, -0.02], [0.1, 0.2, 0.3],
                       R_lin=quat_to_rot(q) if model == "cpi2" else None)
    # Model 2's preintegrals keep gravity inside (CPI eq. 79-80) and are named for what they are.
    p, v = ("delta_p", "delta_v") if model == "cpi2" else ("alpha", "beta")
    expected = {"dt": ref.dt, "R": ref.dR, p: ref.alpha, v: ref.beta, "cov": ref.cov,
                "J_q": ref.J_q, f"J_{p}": ref.J_alpha, f"J_{v}": ref.J_beta,
                f"H_{p}": ref.H_alpha, f"H_{v}": ref.H_beta}
    assert out["gravity_inside"] == (model == "cpi2")
    if model == "cpi2":
        expected.update(O_alpha=ref.O_alpha, O_beta=ref.O_beta)
        assert "alpha" not in out
    else:
        assert "O_alpha" not in out
    for key, value in expected.items():
        np.testing.assert_allclose(np.array(out[key]), value, rtol=1e-6, atol=1e-12, err_msg=key)
    assert np.array(out["cov"]).shape == (15, 15)


def test_cpi2_needs_its_orientation_and_others_refuse_it(imu_csv, capsys) -> None:
    base = ["preintegrate", str(imu_csv), "--t0", _abs(0.0123), "--t1", _abs(0.3321)]
    assert main([*base, "--model", "cpi2"]) == 2
    assert "needs --q-lin" in capsys.readouterr().err
    assert main([*base, "--model", "cpi1", "--q-lin", "1,0,0,0"]) == 2
    assert "cpi2 only" in capsys.readouterr().err


def test_real_euroc_imu(euroc_start, capsys) -> None:
    path = euroc_start / "mav0" / "imu0" / "data.csv"
    assert main(["preintegrate", str(path), "--t0", "1403715278.262", "--t1", "1403715278.562", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["dt"] == pytest.approx(0.3, abs=1e-6)
    assert np.linalg.det(np.array(out["R"])) == pytest.approx(1.0, abs=1e-9)


@pytest.mark.parametrize(
    ("extra", "match"),
    [
        (["--t0", _abs(0.1), "--t1", _abs(0.9)], "outside the IMU data"),
        (["--t0", "soon", "--t1", _abs(0.2)], "--t0 expects a time"),
        (["--t0", _abs(0.1), "--t1", _abs(0.2), "--bg", "1,2"], "--bg expects 3"),
        (["--t0", _abs(0.2), "--t1", _abs(0.1)], "must be after --t0"),
        (["--t0", _abs(0.1), "--t1", _abs(0.2), "--model", "cpi2", "--q-lin", "0,0,0,0"],
         "--q-lin must be a quaternion w,x,y,z of non-zero norm"),
    ],
)
def test_bad_input_exits_2(imu_csv, capsys, extra, match) -> None:
    assert main(["preintegrate", str(imu_csv), *extra]) == 2
    assert match in capsys.readouterr().err


def test_noise_yaml_scales_the_covariance(imu_csv, tmp_path, capsys) -> None:
    from vinkit.datasets import write_imu_yaml
    from vinkit.sensors import EUROC_IMU_NOISE

    yaml_path = tmp_path / "sensor.yaml"
    write_imu_yaml(yaml_path, EUROC_IMU_NOISE.scaled(2.0), 200.0)
    argv = ["preintegrate", str(imu_csv), "--t0", _abs(0.01), "--t1", _abs(0.2), "--json"]
    assert main(argv) == 0
    base = np.array(json.loads(capsys.readouterr().out)["cov"])
    assert main([*argv, "--noise", str(yaml_path)]) == 0
    scaled = np.array(json.loads(capsys.readouterr().out)["cov"])
    np.testing.assert_allclose(scaled, 4.0 * base, rtol=1e-6, atol=1e-30)
