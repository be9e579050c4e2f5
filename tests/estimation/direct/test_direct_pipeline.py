"""The direct VINS end to end: real static stereo frames, a rendered sequence with exact ground truth,
``vinkit run --direct`` outputs and its bad-input errors (exit 2)."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from vinkit.cli.main import main
from vinkit.estimation.direct.pipeline import DirectConfig, load_direct_input, run_direct
from vinkit.geometry import Log


def test_real_static_stereo_frames_drift_below_1_cm(euroc_start: Path):
    """EuRoC V1_01's first 4.75 s (rig at rest), initialized at rest: the estimate stays put."""
    inp = load_direct_input(euroc_start)
    res = run_direct(inp, DirectConfig(init="static"))
    drift = np.linalg.norm(res.p - res.p[0], axis=1)
    rot = max(np.degrees(np.linalg.norm(Log(res.R[0].T @ R))) for R in res.R)
    # tilt against the ground truth: the angle between the estimated and the true gravity direction in
    # the body frame at the last frame
    gt = inp.ds.ground_truth
    t_last = (res.t_ns[-1] - inp.ds.t_origin_ns) * 1e-9
    R_gt = gt.R[int(np.argmin(np.abs(gt.t - t_last)))]
    tilt = np.degrees(np.arccos(np.clip((res.R[-1].T @ [0, 0, 1]) @ (R_gt.T @ [0, 0, 1]), -1, 1)))
    print(f"\nstatic: max drift {1000 * drift.max():.2f} mm, max rotation {rot:.3f} deg, tilt error {tilt:.3f} deg, "
          f"{res.summary()['keyframes']} keyframes, {res.tracking_failures} frames without alignment")
    assert res.tracking_failures <= len(res.t_ns) // 10
    assert drift.max() < 0.01
    assert tilt < 1.0


@pytest.fixture(scope="module")
def rendered(tmp_path_factory) -> Path:
    """3 s of the V1_01 path rendered in its room (stereo, EuRoC calibration and IMU noise)."""
    from vinkit.render.sequence import RenderConfig, render_dataset

    out = tmp_path_factory.mktemp("direct") / "v101_3s"
    render_dataset(RenderConfig(trajectory="euroc_V1_01_easy", duration=3.0, t_offset=10.0, seed=3), out)
    return out


@pytest.mark.slow
def test_cli_run_direct_on_a_rendered_sequence_tracks_the_truth(rendered: Path, tmp_path: Path):
    out = tmp_path / "traj.txt"
    timing = tmp_path / "timing.csv"
    rc = main(["run", str(rendered), "--direct", "--model", "cpi1", "--out", str(out), "--timing", str(timing),
               "--json", "--quiet"])
    assert rc == 0
    traj = np.loadtxt(out)
    assert traj.shape[1] == 8 and len(traj) > 20
    assert timing.read_text().startswith("timestamp_ns,preintegration_s")
    from vinkit.datasets import load_euroc

    gt = load_euroc(rendered, load_features=False).ground_truth
    t = traj[:, 0] - load_euroc(rendered, load_features=False).t_origin_ns * 1e-9
    idx = np.searchsorted(gt.t, t - 1e-6)
    err = np.linalg.norm(traj[:, 1:4] - gt.p[idx], axis=1)  # initialized from the true state: no alignment
    print(f"\nrendered 3 s: position error rms {1000 * np.sqrt(np.mean(err ** 2)):.1f} mm, max {1000 * err.max():.1f} mm")
    assert err.max() < 0.03


def _copy(src: Path, dst: Path, cams=("cam0", "cam1")) -> Path:
    """A light copy of an EuRoC folder: links to the images, real copies of the small files."""
    m = dst / "mav0"
    for sub in ("imu0", "state_groundtruth_estimate0"):
        shutil.copytree(src / "mav0" / sub, m / sub)
    for cam in cams:
        (m / cam / "data").mkdir(parents=True)
        for f in ("data.csv", "sensor.yaml"):
            shutil.copy(src / "mav0" / cam / f, m / cam / f)
        for img in (src / "mav0" / cam / "data").iterdir():
            (m / cam / "data" / img.name).symlink_to(img)
    return dst


def _run_error(folder: Path, tmp_path: Path, capsys) -> str:
    rc = main(["run", str(folder), "--direct", "--out", str(tmp_path / "t.txt"), "--quiet"])
    assert rc == 2
    return capsys.readouterr().err


def test_mono_only_folder_is_a_clear_error(euroc_start: Path, tmp_path: Path, capsys):
    err = _run_error(_copy(euroc_start, tmp_path / "mono", ("cam0",)), tmp_path, capsys)
    assert "stereo pair" in err and "1 camera" in err


def test_missing_image_is_a_clear_error(euroc_start: Path, tmp_path: Path, capsys):
    folder = _copy(euroc_start, tmp_path / "missing")
    victim = sorted((folder / "mav0" / "cam1" / "data").iterdir())[10]
    victim.unlink()
    err = _run_error(folder, tmp_path, capsys)
    assert victim.name in err


def test_stereo_pair_of_different_sizes_is_a_clear_error(euroc_start: Path, tmp_path: Path, capsys):
    folder = _copy(euroc_start, tmp_path / "sizes")
    yml = folder / "mav0" / "cam1" / "sensor.yaml"
    yml.write_text(yml.read_text().replace("resolution: [752, 480]", "resolution: [640, 480]"))
    err = _run_error(folder, tmp_path, capsys)
    assert "same resolution" in err or "640x480" in err


def test_vision_lost_for_4_s_runs_on_the_imu_and_warns(euroc_start: Path, tmp_path: Path, capsys):
    """V1_01's first 4.75 s with every stereo pair but the first two and the last three replaced by
    constant (textureless) images: no alignment is accepted for ~45 frames (where iSAM2 threw
    IndeterminateSystemException on the IMU-only graph). The run finishes on the IMU, recovers on
    the textured frames at the end, counts the IMU-only stretch and warns about it."""
    import cv2

    folder = _copy(euroc_start, tmp_path / "blank")
    t0, t1 = (np.loadtxt(folder / "mav0" / c / "data.csv", delimiter=",", dtype=np.int64, usecols=0)
              for c in ("cam0", "cam1"))
    common = np.intersect1d(t0, t1)
    textured = set(common[:2]) | set(common[-3:])
    for cam in ("cam0", "cam1"):
        for img in (folder / "mav0" / cam / "data").iterdir():
            if int(img.stem) not in textured:
                shape = cv2.imread(str(img), cv2.IMREAD_GRAYSCALE).shape
                img.unlink()  # a link to the shared image: write a new file in its place
                cv2.imwrite(str(img), np.full(shape, 128, np.uint8))
    out = tmp_path / "t.txt"
    rc = main(["run", str(folder), "--direct", "--no-loop-closure", "--out", str(out), "--json", "--quiet"])
    assert rc == 0
    s = json.loads(capsys.readouterr().out)
    lost = s["imu_only"]
    print(f"\nvision lost: {lost}, {s['time_split_s']}")
    assert lost["frames"] == s["tracking_failures"] >= 44
    assert lost["longest_frames"] >= 44 and lost["longest_s"] > 4.0 and lost["stretches_over_limit"] == 1
    assert lost["frames"] < s["frames_processed"] - 1  # the last textured frames are aligned again
    assert any("vision lost for" in w and f"{lost['longest_frames']} frames" in w for w in s["warnings"])
    traj = np.loadtxt(out)
    assert len(traj) == s["frames_processed"] and np.all(np.isfinite(traj))
    # static start, 4.5 s on the IMU alone: drift well under a metre
    assert np.linalg.norm(traj[:, 1:4] - traj[0, 1:4], axis=1).max() < 1.0


def test_direct_rejects_options_of_the_sliding_window_vio(euroc_start: Path, tmp_path: Path, capsys):
    rc = main(["run", str(euroc_start), "--direct", "--mono", "--out", str(tmp_path / "t.txt")])
    assert rc == 2
    assert "--mono" in capsys.readouterr().err


def test_summary_json_reports_keyframes_loop_closures_and_time_split(euroc_start: Path, tmp_path: Path, capsys):
    pytest.importorskip("rerun")
    rc = main(["run", str(euroc_start), "--direct", "--no-loop-closure", "--model", "discrete", "--accel-bias",
               "0.01,0.02,0.03", "--out", str(tmp_path / "t.txt"), "--rerun", str(tmp_path / "g.rrd"), "--json",
               "--quiet"])
    assert rc == 0
    s = json.loads(capsys.readouterr().out)
    assert s["keyframes"] >= 1 and s["model"] == "discrete" and s["config"]["loop_closure"] is False
    assert s["config"]["accel_bias"] == [0.01, 0.02, 0.03]
    assert set(s["loop_closures"]) >= {"accepted", "rejected", "rejected_by"}
    assert set(s["time_split_s"]) >= {"alignment", "keyframes", "isam2", "preintegration", "other"}
    from rerun.chunk import RrdReader

    cols = {}
    for chunk in RrdReader(s["rerun"]).stream():
        rb = chunk.to_record_batch()
        for name in rb.schema.names:
            cols.setdefault((chunk.entity_path, name), []).extend(rb.column(name).to_pylist())
    traj = np.loadtxt(tmp_path / "t.txt")
    kf = np.array(cols[("/world/keyframes", "Points3D:positions")][0])
    assert len(kf) == s["keyframes"]
    np.testing.assert_allclose(kf[0], traj[s["keyframe_frames"][0], 1:4], atol=1e-6)
    assert len(cols[("/world/graph/keyframes", "LineStrips3D:strips")][0]) == s["keyframes"] - 1
    assert len(cols[("/world/graph/loop_closures", "LineStrips3D:strips")][0]) == s["loop_closures"]["accepted"]
