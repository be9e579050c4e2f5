"""``vinkit closed-form solve`` on a simulated dataset folder and ``mc`` with a few trials."""

from __future__ import annotations

import json

import numpy as np
import pytest

from vinkit.cli.main import main
from vinkit.init import roll_pitch_from_rotation


@pytest.fixture(scope="module")
def sim_dir(tmp_path_factory):
    from vinkit.sim.dataset import SimConfig, simulate_dataset

    out = tmp_path_factory.mktemp("sim")
    cfg = SimConfig(duration=4.0, noise="none", random_walk=False, stereo=False, pixel_noise=0.0,
                    n_features=60, seed=3)
    data = simulate_dataset(cfg, out)
    return out, data


def test_solve_json_matches_simulated_truth(sim_dir, capsys):
    out, data = sim_dir
    rc = main(["closed-form", "solve", str(out), "--t0", "1.0", "--duration", "1.5",
               "--max-images", "16", "--max-features", "12", "--no-gyro-bias", "--json"])
    doc = json.loads(capsys.readouterr().out)
    assert rc == 0
    assert doc["solvability"] == "unique"
    for key in ("v_body", "gravity_body", "roll_deg", "pitch_deg", "solutions", "features"):
        assert key in doc
    assert "bias_gyro" not in doc  # only when refined (--gyro-bias, the default)
    assert doc["options"]["gyro_bias"] is False
    gt = data.ground_truth
    t_abs = data.imu.t[0] + doc["t0"]
    k = int(np.argmin(np.abs(gt.t - t_abs)))
    assert abs(gt.t[k] - t_abs) < 1e-3
    v_true = gt.R[k].T @ gt.v[k]
    roll, pitch = np.degrees(roll_pitch_from_rotation(gt.R[k]))
    assert np.linalg.norm(np.array(doc["v_body"]) - v_true) < 0.02 * max(1.0, np.linalg.norm(v_true))
    assert abs(doc["roll_deg"] - roll) < 0.2 and abs(doc["pitch_deg"] - pitch) < 0.2
    assert abs(np.linalg.norm(doc["gravity_body"]) - 9.81) < 1e-9


def test_solve_bad_window_is_a_clear_error(sim_dir, capsys):
    out, _ = sim_dir
    assert main(["closed-form", "solve", str(out), "--t0", "100", "--duration", "1", "--json"]) == 2
    assert "frame" in capsys.readouterr().err


def test_mc_json_keys(capsys):
    rc = main(["closed-form", "mc", "--protocol", "fnt", "--features", "2", "--trials", "2",
               "--workers", "1", "--json"])
    doc = json.loads(capsys.readouterr().out)
    assert rc == 0
    assert set(doc) == {"results"} and set(doc["results"]) == {"2"}
    entry = doc["results"]["2"]
    assert set(entry) == {"E_v", "E_scale_pct", "E_roll_deg", "E_pitch_deg", "trials", "failed"}
    assert entry["trials"] == 2
    assert main(["closed-form", "mc", "--features", "0", "--trials", "1"]) == 2


def test_mc_bound_reports_the_cramer_rao_bound_of_the_same_trials(capsys):
    rc = main(["closed-form", "mc", "--protocol", "fnt", "--features", "1,5", "--trials", "3", "--images", "11",
               "--workers", "1", "--bound", "--json"])
    doc = json.loads(capsys.readouterr().out)
    assert rc == 0 and set(doc) == {"results", "cramer_rao_bound"}
    b1, b5 = doc["cramer_rao_bound"]["1"], doc["cramer_rao_bound"]["5"]
    assert b1["unobservable"] == 0 and all(b1[k] > 0 for k in ("E_v", "E_scale_pct", "E_roll_deg"))
    assert b5["E_scale_pct"] < b1["E_scale_pct"]  # more features, more information
    # One feature in three images has infinitely many solutions: no finite bound (Table 3.1).
    main(["closed-form", "mc", "--features", "1", "--trials", "2", "--images", "3", "--workers", "1",
          "--bound", "--json"])
    doc = json.loads(capsys.readouterr().out)
    assert doc["cramer_rao_bound"]["1"]["unobservable"] == 2 and doc["results"]["1"]["failed"] == 2


def test_solve_flags_a_solution_that_fails_its_chi_square(tmp_path, capsys):
    """The simulator's circle preset with gyro-bias refinement lands in a wrong minimum (issue 17):
    reported as unreliable, with the test's numbers, never as a plain answer."""
    from vinkit.sim.dataset import SimConfig, simulate_dataset

    simulate_dataset(SimConfig(trajectory="circle"), tmp_path)
    base = ["closed-form", "solve", str(tmp_path), "--t0", "0", "--duration", "1", "--max-images", "8",
            "--max-features", "40", "--json"]
    assert main([*base, "--no-gyro-bias"]) == 0
    good = json.loads(capsys.readouterr().out)
    assert good["status"] == "ok" and good["quality"]["dof"] == 2 * 8 * 40 - (5 + 3 * 40)
    assert main(base) == 0  # gyro-bias refinement, the default
    out = capsys.readouterr()
    bad = json.loads(out.out)
    assert bad["status"] == "unreliable" and bad["quality"]["p_value"] < 1e-3
    assert "fails its chi-square test" in out.err
