"""A hole in the IMU data inside the integration window is an error, never integrated across."""

from __future__ import annotations

import json
from decimal import Decimal

import numpy as np
import pytest

from vinkit.cli.main import main
from vinkit.sim.dataset import SimConfig, simulate_dataset


@pytest.fixture(scope="module")
def holed(tmp_path_factory):
    out = tmp_path_factory.mktemp("holes")
    data = simulate_dataset(SimConfig(trajectory="random-icra", duration=6.0, n_features=40, stereo=False), out)
    csv = out / "mav0" / "imu0" / "data.csv"
    lines = csv.read_text().splitlines(keepends=True)
    t = data.imu.t
    keep = [lines[0]] + [ln for ln, ti in zip(lines[1:], t, strict=True) if not 3.0 < ti < 4.0]
    csv.write_text("".join(keep))
    return out, data


def _abs(data, t: float) -> str:
    return str(Decimal(int(data.trajectory.t_origin_ns)) / Decimal(10**9) + Decimal(repr(t)))


def test_preintegrate_refuses_a_window_across_the_hole(holed, capsys):
    out, data = holed
    csv = str(out / "mav0" / "imu0" / "data.csv")
    assert main(["preintegrate", csv, "--t0", _abs(data, 2.5), "--t1", _abs(data, 4.5), "--json"]) == 2
    err = capsys.readouterr().err
    assert "hole" in err and "2 sample periods" in err and csv in err
    assert main(["preintegrate", csv, "--t0", _abs(data, 1.0), "--t1", _abs(data, 2.5), "--json"]) == 0


def test_closed_form_refuses_a_window_across_the_hole(holed, capsys):
    out, _ = holed
    assert main(["closed-form", "solve", str(out), "--t0", "2.5", "--duration", "2", "--json"]) == 2
    assert "hole" in capsys.readouterr().err
    assert main(["closed-form", "solve", str(out), "--t0", "0.5", "--duration", "2", "--json"]) == 0
    assert np.isfinite(json.loads(capsys.readouterr().out)["residual_rms_deg"])
