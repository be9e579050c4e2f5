"""``--calib-error``: the grammar, exact perturbation sizes, data made with the truth, the truth read back."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from vinkit.cli import simulate as simulate_cli
from vinkit.cli.main import main
from vinkit.datasets import load_euroc, read_camera_yaml, read_features_csv
from vinkit.datasets.kalibr import read_camchain
from vinkit.errors import VinkitError
from vinkit.geometry.so3 import Log
from vinkit.sim import SimConfig, simulate_dataset
from vinkit.sim.calib_error import (
    CALIB_ERROR_GRAMMAR,
    CalibError,
    draw_calib_error,
    parse_calib_error,
    read_calib_truth,
)
from vinkit.sim.camera import undistort

SPEC = "rot=2deg,trans=3cm,focal=1%,center=1.5px,td=8ms"
ARGS = ["simulate", "--trajectory", "circle", "--duration", "1", "--cam-rate", "10", "--features", "15",
        "--seed", "3"]


@pytest.mark.parametrize(("text", "expected"), [
    ("rot=2deg,trans=3cm,focal=1%,td=8ms",
     CalibError(rot_rad=np.deg2rad(2.0), trans_m=0.03, focal=0.01, td_ns=8_000_000)),
    ("rot=0.01rad", CalibError(rot_rad=0.01)),
    (" rot = 5 mrad , trans=2mm ", CalibError(rot_rad=0.005, trans_m=0.002)),
    ("trans=0.1m,center=2px", CalibError(trans_m=0.1, center_px=2.0)),
    ("focal=0.02,center=0.5", CalibError(focal=0.02, center_px=0.5)),
    ("td=-3.5us", CalibError(td_ns=-3500)),
    ("td=0.25s,FOCAL=1e-1%", CalibError(td_ns=250_000_000, focal=0.001)),
])
def test_parse_good_specs(text, expected):
    got = parse_calib_error(text)
    assert got.td_ns == expected.td_ns
    np.testing.assert_allclose([got.rot_rad, got.trans_m, got.focal, got.center_px],
                               [expected.rot_rad, expected.trans_m, expected.focal, expected.center_px],
                               rtol=1e-15, atol=0)


@pytest.mark.parametrize(("text", "named"), [
    ("rot=2", "'rot=2'"), ("rot=2deg,rot=1deg", "given twice"), ("scale=1%", "unknown key 'scale'"),
    ("trans=3km", "'trans=3km'"), ("focal=100%", "below 100"), ("rot=-1deg", "'rot=-1deg'"),
    ("", "empty"), ("rot:2deg", "'rot:2deg'"), ("td=8ms,", "''"), ("td=ms", "'td=ms'"), ("center=2mm", "'center=2mm'"),
])
def test_parse_bad_specs_name_the_token_and_the_grammar(text, named):
    with pytest.raises(VinkitError) as err:
        parse_calib_error(text)
    assert named in str(err.value) and CALIB_ERROR_GRAMMAR in str(err.value)


def test_cli_help_spells_the_grammar():
    assert simulate_cli.CALIB_ERROR_GRAMMAR == CALIB_ERROR_GRAMMAR


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    root = tmp_path_factory.mktemp("calib_error")
    assert main(ARGS + ["--out", str(root / "true"), "--json"]) == 0
    assert main(ARGS + ["--calib-error", SPEC, "--out", str(root / "wrong"), "--json"]) == 0
    return root / "true", root / "wrong"


def _frames(folder, cam):
    return np.loadtxt(folder / "mav0" / f"cam{cam}" / "data.csv", delimiter=",", usecols=0, dtype=np.int64)


def test_written_calibration_differs_from_the_truth_by_exactly_the_spec(runs):
    true_dir, wrong_dir = runs
    for c in (0, 1):
        true = read_camera_yaml(true_dir / "mav0" / f"cam{c}" / "sensor.yaml")
        wrong = read_camera_yaml(wrong_dir / "mav0" / f"cam{c}" / "sensor.yaml")
        dR = np.asarray(true.T_BS)[:3, :3].T @ np.asarray(wrong.T_BS)[:3, :3]
        assert abs(np.linalg.norm(Log(dR)) - np.deg2rad(2.0)) < 1e-9
        dp = np.asarray(wrong.T_BS)[:3, 3] - np.asarray(true.T_BS)[:3, 3]
        assert abs(np.linalg.norm(dp) - 0.03) < 1e-12
        ratio = np.array(wrong.intrinsics[:2]) / np.array(true.intrinsics[:2])
        assert ratio[0] == pytest.approx(ratio[1], abs=1e-14)
        assert min(abs(ratio[0] - 1.01), abs(ratio[0] - 0.99)) < 1e-12
        assert np.linalg.norm(np.subtract(wrong.intrinsics[2:], true.intrinsics[2:])) == pytest.approx(1.5, abs=1e-12)
        assert (wrong.distortion, wrong.resolution) == (true.distortion, true.resolution)
        # t_true = t_written + td, exactly in ns.
        np.testing.assert_array_equal(_frames(true_dir, c) - _frames(wrong_dir, c), 8_000_000)


def test_imu_and_truth_unchanged_features_made_with_the_true_calibration(runs):
    true_dir, wrong_dir = runs
    for name in ("imu0/data.csv", "imu0/sensor.yaml", "state_groundtruth_estimate0/data.csv", "landmarks.csv"):
        assert (true_dir / "mav0" / name).read_bytes() == (wrong_dir / "mav0" / name).read_bytes()
    a, b = read_features_csv(true_dir / "mav0/features.csv"), read_features_csv(wrong_dir / "mav0/features.csv")
    np.testing.assert_array_equal(a.t_ns - b.t_ns, 8_000_000)
    np.testing.assert_array_equal(a.cam_id, b.cam_id)
    np.testing.assert_array_equal(a.feature_id, b.feature_id)
    np.testing.assert_array_equal(a.uv, b.uv)
    # Normalized coordinates: what the reported intrinsics make of the true pixels.
    for c in (0, 1):
        wrong = read_camera_yaml(wrong_dir / "mav0" / f"cam{c}" / "sensor.yaml")
        sel = b.cam_id == c
        np.testing.assert_allclose(b.xy[sel], undistort(wrong, b.uv[sel]), atol=1e-9)
        assert np.abs(b.xy[sel] - a.xy[sel]).max() > 1e-4
    ds = load_euroc(wrong_dir)
    assert ds.cameras[0].calib.intrinsics == read_camera_yaml(wrong_dir / "mav0/cam0/sensor.yaml").intrinsics


def test_truth_files_give_the_true_calibration(runs):
    true_dir, wrong_dir = runs
    truth = read_calib_truth(wrong_dir)
    assert truth.spec == SPEC and truth.td_ns == 8_000_000
    chain, shifts = read_camchain(wrong_dir / "mav0" / "camchain_truth.yaml")
    assert shifts == [0.008, 0.008]
    for c in (0, 1):
        true = read_camera_yaml(true_dir / "mav0" / f"cam{c}" / "sensor.yaml")
        for got in (truth.calibs[c], chain[c]):
            assert got.intrinsics == true.intrinsics and got.distortion == true.distortion
            np.testing.assert_allclose(got.T_BS, true.T_BS, rtol=0, atol=1e-15)
        # The recorded error turns the truth into what sensor.yaml says.
        wrong = read_camera_yaml(wrong_dir / "mav0" / f"cam{c}" / "sensor.yaml")
        rebuilt = truth.errors[c].apply(truth.calibs[c])
        np.testing.assert_allclose(rebuilt.T_BS, wrong.T_BS, rtol=0, atol=1e-15)
        np.testing.assert_allclose(rebuilt.intrinsics, wrong.intrinsics, rtol=1e-15)
        assert np.linalg.norm(truth.errors[c].rotation_rad) == pytest.approx(np.deg2rad(2.0), abs=1e-15)
    config = SimConfig.from_yaml(wrong_dir / "sim.yaml")
    assert config.calib_error == SPEC and SimConfig.from_yaml(true_dir / "sim.yaml").calib_error is None


def test_draws_are_seeded_and_independent_of_the_keys():
    a = draw_calib_error("rot=1deg,trans=1cm", 2, seed=7)
    b = draw_calib_error("rot=1deg,trans=1cm", 2, seed=7)
    c = draw_calib_error("rot=3deg,focal=1%", 2, seed=7)
    d = draw_calib_error("rot=1deg,trans=1cm", 2, seed=8)
    np.testing.assert_array_equal(a.cameras[1].rotation_rad, b.cameras[1].rotation_rad)
    np.testing.assert_allclose(3 * a.cameras[0].rotation_rad, c.cameras[0].rotation_rad, rtol=1e-14)
    assert not np.allclose(a.cameras[0].rotation_rad, d.cameras[0].rotation_rad)
    assert not np.allclose(a.cameras[0].rotation_rad, a.cameras[1].rotation_rad)


def test_extrinsics_only_leave_the_normalized_coordinates_alone():
    config = SimConfig(trajectory="circle", duration=0.5, cam_rate=10, n_features=10, seed=1)
    base = simulate_dataset(config)
    wrong = simulate_dataset(dataclasses.replace(config, calib_error="rot=1deg,td=-2ms"))
    np.testing.assert_array_equal(base.tracks.xy, wrong.tracks.xy)
    np.testing.assert_array_equal(base.tracks.t_ns - wrong.tracks.t_ns, -2_000_000)  # t_true - t_written = td
    assert wrong.true_calibs[0].intrinsics == wrong.calibs[0].intrinsics
    np.testing.assert_array_equal(base.imu.gyro, wrong.imu.gyro)


def test_bad_specs_exit_2(tmp_path, capsys):
    assert main(ARGS + ["--calib-error", "rot=2deg,shear=1%", "--out", str(tmp_path / "a")]) == 2
    err = capsys.readouterr().err
    assert "unknown key 'shear'" in err and "rot=ANGLE" in err
    assert main(ARGS + ["--calib-error", "rot=1deg", "--extrinsic-error", "--out", str(tmp_path / "b")]) == 2
    assert "not both" in capsys.readouterr().err
    assert main(["render", "--calib-error", "td=8", "--out", str(tmp_path / "c")]) == 2
    assert "'td=8'" in capsys.readouterr().err
