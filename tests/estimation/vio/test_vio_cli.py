"""``vinkit run`` / ``vinkit demo`` end to end, and bad input handled with clear messages."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from vio_simdata import rig

from vinkit.cli.main import main
from vinkit.datasets import read_pose_covariance, read_tum
from vinkit.datasets.types import ImuData
from vinkit.errors import VinkitError
from vinkit.estimation.vio.config import VioConfig
from vinkit.estimation.vio.estimator import NavState, SlidingWindowVio
from vinkit.estimation.vio.pipeline import VioInput, run_vio
from vinkit.sensors import EUROC_IMU_NOISE
from vinkit.sim import SimConfig, simulate_dataset


@pytest.fixture(scope="module")
def sim_dir(tmp_path_factory, shared_dir: Path) -> Path:
    out = tmp_path_factory.mktemp("vio_sim")
    traj = shared_dir / "data" / "trajectories" / "euroc_V1_01_easy.txt"
    simulate_dataset(SimConfig(trajectory=str(traj), duration=2.0, t_offset=20.0, n_features=30,
                               cam_rate=10.0, seed=3), out)
    return out


def test_run_writes_a_tum_trajectory_of_every_frame(sim_dir: Path, tmp_path: Path, capsys):
    out = tmp_path / "traj.txt"
    timing = tmp_path / "timing.csv"
    assert main(["run", str(sim_dir), "--out", str(out), "--mono", "--json", "--quiet",
                 "--timing", str(timing)]) == 0
    summary = json.loads(capsys.readouterr().out)
    traj = read_tum(out)
    assert summary["frames_processed"] == summary["frames_in_input"] == len(traj) == 21  # 0..2 s, 10 Hz
    assert summary["init"]["method"] == "dynamic" and summary["cameras"] == 1
    assert np.all(np.diff(traj.t) > 0)
    rows = np.loadtxt(timing, delimiter=",", skiprows=1)
    assert rows.shape == (21, 6)
    assert timing.read_text().splitlines()[0].split(",")[1] == "initialization_s"
    assert rows[0, 1] > 0 and np.all(rows[1:, 1] == 0)  # the whole start, in the first frame
    # The split covers the whole run: its parts (with the named remainder) sum to the wall time.
    split = summary["time_split_s"]
    assert split["initialization"] == pytest.approx(rows[0, 1], abs=1e-5)
    assert sum(split.values()) == pytest.approx(summary["wall_s"], rel=1e-9)


def test_run_writes_pose_covariances_that_eval_reads(sim_dir: Path, tmp_path: Path, capsys):
    out, cov = tmp_path / "traj.txt", tmp_path / "cov.txt"
    assert main(["run", str(sim_dir), "--out", str(out), "--covariance", str(cov), "--quiet", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["covariance"] == str(cov)
    traj = read_tum(out)
    t_cov, P = read_pose_covariance(cov)  # refuses a matrix that is not SPD
    assert np.allclose(t_cov, traj.t) and P.shape == (len(traj), 6, 6)
    gt = sim_dir / "mav0" / "state_groundtruth_estimate0" / "data.csv"
    assert main(["eval", str(out), str(gt), "--covariance", str(cov), "--json"]) == 0
    nees = json.loads(capsys.readouterr().out)["nees"]
    assert nees["n"] == len(traj) and np.isfinite([nees["mean"], nees["tilt"], nees["yaw"], nees["pos"]]).all()
    assert main(["run", str(sim_dir), "--out", str(out), "--direct", "--covariance", str(cov)]) == 2
    assert "--covariance is written by the sliding-window VIO only" in capsys.readouterr().err


def test_run_writes_a_rerun_recording_of_every_frame(sim_dir: Path, tmp_path: Path, capsys):
    pytest.importorskip("rerun", reason="rerun-sdk (the viz extra) is not installed")
    from rerun.chunk import RrdReader

    rrd = tmp_path / "run.rrd"
    assert main(["run", str(sim_dir), "--out", str(tmp_path / "t.txt"), "--mono", "--quiet", "--json",
                 "--rerun", str(rrd)]) == 0
    assert json.loads(capsys.readouterr().out)["rerun"] == str(rrd)
    rows = {c.entity_path: 0 for c in RrdReader(rrd).stream()}
    for c in RrdReader(rrd).stream():
        rows[c.entity_path] += c.num_rows
    assert rows["/world/body"] == 21 and rows["/world/landmarks"] == 21


def test_run_without_rerun_sdk_fails_before_running(sim_dir: Path, tmp_path: Path, capsys, monkeypatch):
    monkeypatch.setitem(__import__("sys").modules, "rerun", None)  # import rerun -> ImportError
    assert main(["run", str(sim_dir), "--out", str(tmp_path / "t.txt"), "--rerun", str(tmp_path / "r.rrd")]) == 2
    assert "pip install 'vinkit[viz]'" in capsys.readouterr().err
    assert not (tmp_path / "t.txt").exists()


def test_run_reports_missing_inputs(tmp_path: Path, capsys):
    assert main(["run", str(tmp_path / "nowhere"), "--out", str(tmp_path / "t.txt")]) == 2
    assert "not found" in capsys.readouterr().err
    assert not (tmp_path / "t.txt").exists()


def test_frame_time_going_backwards_is_refused():
    vio = SlidingWindowVio(rig(False), np.arange(0, 2, 0.005),
                           np.zeros((400, 3)), np.tile([0, 0, 9.81], (400, 1)), EUROC_IMU_NOISE, 450.0)
    s = NavState(np.eye(3), np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(3))
    none = (np.zeros(0, int), np.zeros(0, int), np.zeros((0, 2)))
    vio.initialize(0.5, 0, *none, s)
    vio.add_frame(0.6, 1, *none)
    with pytest.raises(VinkitError, match="does not increase"):
        vio.add_frame(0.55, 2, *none)


def test_imu_gap_inside_the_camera_stream_restarts_after_it(sim_dir: Path, shared_dir: Path):
    """A 0.4 s hole in the IMU: the state cannot be carried across, so the run starts again after
    it (and says so) instead of integrating across it or stopping; with too little data after the
    hole to start again it stops there, with the trajectory so far and the reason."""
    from vinkit.estimation.vio.pipeline import load_input

    d = simulate_dataset(SimConfig(trajectory=str(shared_dir / "data" / "trajectories" / "euroc_V1_01_easy.txt"),
                                   duration=5.0, t_offset=20.0, n_features=40, cam_rate=10.0, seed=3))
    t = d.imu.t
    keep = (t < 1.5) | (t > 1.9)  # a 0.4 s hole
    inp = VioInput(ImuData(t[keep], d.imu.gyro[keep], d.imu.accel[keep], d.imu.t_origin_ns), EUROC_IMU_NOISE,
                   d.tracks, d.calibs, d.trajectory.t_origin_ns, "sim")
    res = run_vio(inp, VioConfig())
    r = res.init["restarts"][0]
    assert "gap" in r["why"] and r["restarted_at_s"] >= 1.9
    assert not np.any((res.t > 1.5) & (res.t < 1.9))  # nothing inside the hole
    assert np.all(np.isfinite(res.p)) and res.t[-1] > 4.5
    with pytest.raises(VinkitError, match="gap"):
        run_vio(inp, VioConfig(max_restarts=0))
    short = load_input(sim_dir, mono=True)
    ts = short.imu.t
    cut = (ts < ts[0] + 0.8) | (ts > ts[0] + 1.75)  # 3 frames left after it: no closed-form window
    short = VioInput(ImuData(ts[cut], short.imu.gyro[cut], short.imu.accel[cut], short.imu.t_origin_ns),
                     short.noise, short.features, short.calibs, short.t_origin_ns, "sim")
    res = run_vio(short, VioConfig())
    assert res.t[-1] < ts[0] + 0.81 and any("re-initializing after it failed" in w for w in res.warnings)


def test_bad_config_names_the_argument():
    with pytest.raises(VinkitError, match="--model"):
        VioConfig(model="euler")


def test_divergence_is_never_a_silent_trajectory(sim_dir: Path):
    """A gross accelerometer scale error (wrong units): the estimate diverges, every restart
    diverges or cannot initialize, and the run stops there with the trajectory so far and the
    reason (or, with no restart allowed, with the error) instead of a wrong trajectory."""
    from vinkit.estimation.vio.pipeline import load_input

    inp = load_input(sim_dir, mono=True)
    bad = VioInput(ImuData(inp.imu.t, inp.imu.gyro, 30.0 * inp.imu.accel, inp.imu.t_origin_ns),
                   inp.noise, inp.features, inp.calibs, inp.t_origin_ns, "sim")
    s0 = NavState(np.eye(3), np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(3))
    res = run_vio(bad, VioConfig(), init="given", initial_state=s0)
    assert any("diverged" in w for w in res.warnings)
    assert res.summary()["processed_fraction"] < 1.0
    assert np.all(np.linalg.norm(res.v, axis=1) <= VioConfig().max_speed)
    with pytest.raises(VinkitError, match="diverged"):
        run_vio(bad, VioConfig(max_restarts=0), init="given", initial_state=s0)


def test_header_only_tracks_and_tracks_seen_once(sim_dir: Path, tmp_path: Path, capsys):
    """No observation at all: a clear error naming the input. Every feature seen once (no track,
    no stereo match): the run is IMU dead reckoning, and the summary says so."""
    import shutil

    empty = tmp_path / "empty"
    shutil.copytree(sim_dir, empty)
    lines = (empty / "mav0" / "features.csv").read_text().splitlines()
    (empty / "mav0" / "features.csv").write_text(lines[0] + "\n")
    assert main(["run", str(empty), "--out", str(tmp_path / "a.txt"), "--quiet"]) == 2
    assert "hold no observation" in capsys.readouterr().err
    once = tmp_path / "once"
    shutil.copytree(sim_dir, once)
    rows = [line.split(",") for line in lines[1:]]
    for i, r in enumerate(rows):
        r[2] = str(i)  # a new feature id on every row
    (once / "mav0" / "features.csv").write_text("\n".join([lines[0]] + [",".join(r) for r in rows]) + "\n")
    from vinkit.estimation.vio.pipeline import load_input

    inp = load_input(once)
    res = run_vio(inp, VioConfig(), init="given",
                  initial_state=NavState(np.eye(3), np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(3)))
    assert any("dead reckoning" in w for w in res.warnings)


def test_an_unusable_ground_truth_file_is_not_read(sim_dir: Path, tmp_path: Path):
    """The VIO never uses ground truth, so a broken one in the folder is no reason to fail."""
    import shutil

    folder = tmp_path / "gt_empty"
    shutil.copytree(sim_dir, folder)
    gt = folder / "mav0" / "state_groundtruth_estimate0" / "data.csv"
    gt.write_text(gt.read_text().splitlines()[0] + "\n")
    assert main(["run", str(folder), "--out", str(tmp_path / "t.txt"), "--quiet"]) == 0
    assert len(read_tum(tmp_path / "t.txt")) > 10
