"""The estimator YAML file: every VioConfig field, round trip, errors that name file, line, field."""

from __future__ import annotations

import dataclasses

import pytest

from vinkit.cli.main import main
from vinkit.errors import VinkitError
from vinkit.estimation.vio.config import VioConfig


def test_dump_and_load_round_trip_every_field(tmp_path, capsys):
    cfg = VioConfig(model="cpi1", pose_window=11, cauchy_k=None, accel_bias=(0.1, -0.2, 0.0), covariance=True)
    path = tmp_path / "vio.yaml"
    path.write_text(cfg.to_yaml())
    assert VioConfig.from_yaml(path) == cfg
    assert set(cfg.to_dict()) == {f.name for f in dataclasses.fields(VioConfig)}
    # The CLI prints the same file, and its options override the estimator file.
    assert main(["run", "--dump-config", "--config", str(path), "--pose-window", "5"]) == 0
    out = tmp_path / "out.yaml"
    out.write_text(capsys.readouterr().out)
    assert VioConfig.from_yaml(out) == dataclasses.replace(cfg, pose_window=5)


@pytest.mark.parametrize(("text", "message"), [
    ("model: cpi2\npose_windw: 3\n", r"vio.yaml:2: unknown field 'pose_windw'"),
    ("inertial_window: six\n", r"vio.yaml:1: field 'inertial_window' expects int, got 'six'"),
    ("accel_bias: [1, 2]\n", r"vio.yaml:1: field 'accel_bias' expects a list of 3 numbers"),
    ("covariance: 1\n", r"field 'covariance' expects bool"),
    ("model: [cpi2\n", r"vio.yaml:\d+: not valid YAML"),
    ("- 1\n- 2\n", r"expected a mapping of VioConfig fields"),
    ("imu_noise_scale: -1\n", r"imu_noise_scale must be a finite number > 0, got -1.0"),
    ("min_depth: 5\nmax_depth: 2\n", r"max_depth must exceed min_depth"),
])
def test_bad_estimator_files_are_named(tmp_path, text, message):
    path = tmp_path / "vio.yaml"
    path.write_text(text)
    with pytest.raises(VinkitError, match=message):
        VioConfig.from_yaml(path)


def test_missing_file_and_missing_arguments(tmp_path, capsys):
    with pytest.raises(VinkitError, match="cannot read the estimator file"):
        VioConfig.from_yaml(tmp_path / "absent.yaml")
    assert main(["run", str(tmp_path)]) == 2
    assert "--out are required" in capsys.readouterr().err
