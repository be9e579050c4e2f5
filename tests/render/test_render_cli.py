"""``vinkit render`` end to end: layout, shared IMU, corners, bad input, and pixels -> front end -> VIO."""

from __future__ import annotations

import dataclasses
import json

import cv2
import numpy as np
import pytest

from vinkit.cli.main import main
from vinkit.datasets import load_euroc, read_camera_yaml, read_features_csv
from vinkit.render.sequence import load_rendered
from vinkit.render.truth import score_tracks
from vinkit.sim.presets import EUROC_CAM0


@pytest.fixture(scope="module")
def rendered(tmp_path_factory, shared_dir):
    out = tmp_path_factory.mktemp("render") / "v1"
    corners = out.parent / "corners.csv"
    # 4 s in motion along the real V1_01 path.
    rc = main(["render", "--trajectory", "euroc_V1_01_easy", "--t-offset", "20", "--duration", "4",
               "--out", str(out), "--landmarks-out", str(corners), "--depth", "--json"])
    assert rc == 0
    return out, corners


def test_layout_calibration_and_imu_shared_with_simulate(rendered, tmp_path, capsys):
    out, _ = rendered
    ds = load_euroc(out)
    assert len(ds.cameras) == 2 and len(ds.cameras[0]) == 81
    np.testing.assert_array_equal(ds.cameras[0].t_ns, ds.cameras[1].t_ns)
    img = ds.cameras[1].image(40)
    assert img.shape == (480, 752) and img.dtype == np.uint8 and img.std() > 10
    assert ds.cameras[0].calib.distortion_model == EUROC_CAM0.distortion_model
    np.testing.assert_allclose(ds.cameras[0].calib.T_BS, EUROC_CAM0.T_BS)
    assert ds.features is None  # tracks come from the images
    sim = tmp_path / "sim"
    assert main(["simulate", "--trajectory", "euroc_V1_01_easy", "--t-offset", "20", "--duration", "4",
                 "--out", str(sim), "--json"]) == 0
    capsys.readouterr()
    assert (sim / "mav0" / "imu0" / "data.csv").read_text() == (out / "mav0" / "imu0" / "data.csv").read_text()


def test_corner_projections_are_the_true_ones(rendered):
    out, corners = rendered
    seq = load_rendered(out)
    rows = np.loadtxt(corners, delimiter=",", skiprows=1)
    stamps = np.loadtxt(corners, delimiter=",", skiprows=1, usecols=0, dtype=np.int64)
    assert len(rows) > 50
    frame = {int(t): k for k, t in enumerate(seq.frame_ns)}
    for row, t_ns in list(zip(rows, stamps, strict=True))[:: max(1, len(rows) // 40)]:
        cam = int(row[1])
        R_WC, p_WC = seq.camera_pose(cam, seq.frame_t[frame[int(t_ns)]])
        P_C = (row[5:8] - p_WC) @ R_WC
        xy = P_C[:2] / P_C[2]
        uv = seq.renderer.cams[cam].model.normalized_to_pixel(xy)[0]
        np.testing.assert_allclose(row[3:5], uv, atol=1e-9)
    # Depth maps [mm] agree with ray casting of the same pixels.
    k = 30
    dmap = cv2.imread(str(out / "mav0" / "cam1" / "data" / ".." / "depth" / f"{seq.frame_ns[k]}.png"),
                      cv2.IMREAD_UNCHANGED)
    assert dmap.dtype == np.uint16
    R_WC, p_WC = seq.camera_pose(1, seq.frame_t[k])
    uv = np.array([[100.0, 50.0], [376.0, 240.0], [700.0, 420.0]])
    z = ((seq.renderer.world_points(1, R_WC, p_WC, uv) - p_WC) @ R_WC)[:, 2]
    np.testing.assert_allclose(dmap[uv[:, 1].astype(int), uv[:, 0].astype(int)] * 1e-3, z, atol=5e-4)
    # The re-rendered image of a frame is the written one, bit for bit.
    k = 17
    written = cv2.imread(str(out / "mav0" / "cam0" / "data" / f"{seq.frame_ns[k]}.png"), cv2.IMREAD_GRAYSCALE)
    np.testing.assert_array_equal(written, seq.image(k, 0))


def test_front_end_tracks_against_the_truth(rendered, tmp_path, capsys):
    out, _ = rendered
    feats = tmp_path / "features.csv"
    assert main(["track", str(out), "--out", str(feats), "--json", "--quiet"]) == 0
    capsys.readouterr()
    s = score_tracks(load_rendered(out), read_features_csv(feats)).summary()
    assert s["tracks"] > 200
    assert s["temporal_median_px"] < 0.3 and s["stereo_median_px"] < 0.3
    assert s["outlier_track_fraction"] < 0.05


@pytest.mark.parametrize("args, message", [
    (["--scene", "kitchen"], "unknown scene 'kitchen'"),
    (["--trajectory", "nowhere_path"], "nor a shared trajectory"),
    (["--sensor-noise", "-1"], "noise std >= 0"),
])
def test_bad_input_is_refused_before_rendering(tmp_path, capsys, args, message, shared_dir):
    out = tmp_path / "r"
    assert main(["render", "--duration", "1", "--out", str(out), *args]) == 2
    assert message in capsys.readouterr().err
    assert not (out / "mav0" / "cam0" / "data").exists()


def test_path_leaving_the_scene_and_unwritable_out(tmp_path, capsys, shared_dir):
    scene = tmp_path / "small.yaml"
    scene.write_text("room: {min: [-1, -1, 0], max: [1, 1, 2]}\n")
    out = tmp_path / "r"
    assert main(["render", "--duration", "2", "--t-offset", "20", "--scene", str(scene), "--out", str(out)]) == 2
    assert "leaves the scene's room" in capsys.readouterr().err
    assert not (out / "mav0" / "cam0" / "data").exists()
    assert main(["render", "--duration", "1", "--out", "/proc/vinkit_render"]) == 2
    assert "cannot write" in capsys.readouterr().err


@pytest.mark.slow
@pytest.mark.parametrize("cameras", ["euroc", "fisheye"])
def test_pixels_to_trajectory_with_no_ground_truth(tmp_path, capsys, shared_dir, cameras):
    """Rendered images -> front end -> VIO with its own initialization, radial-tangential and
    equidistant (fisheye) lenses end to end: millimetre ATE (1.8 / 3.8 mm when written)."""
    out = tmp_path / "v1"
    assert main(["render", "--trajectory", "euroc_V1_01_easy", "--t-offset", "20", "--duration", "10",
                 "--cam-rate", "10", "--cameras", cameras, "--out", str(out), "--json"]) == 0
    traj = tmp_path / "traj.txt"
    assert main(["run", str(out), "--out", str(traj), "--json"]) == 0
    capsys.readouterr()
    gt = out / "mav0" / "state_groundtruth_estimate0" / "data.csv"
    assert main(["eval", str(traj), str(gt), "--align", "posyaw", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["ate"]["rmse_m"] < 0.02, report["ate"]
    if cameras == "fisheye":
        calib = read_camera_yaml(out / "mav0" / "cam0" / "sensor.yaml")
        assert calib.distortion_model == "equidistant" and calib.resolution == (512, 512)


@pytest.mark.parametrize("scene", ["corridor", "boxes"])
def test_named_scenes_render(tmp_path, capsys, scene, shared_dir):
    out = tmp_path / scene
    assert main(["render", "--duration", "0.3", "--t-offset", "20", "--scene", scene, "--out", str(out),
                 "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["quads"] == (6 if scene == "corridor" else 6 + 6 * len(load_rendered(out).scene.boxes))
    img = cv2.imread(str(next((out / "mav0" / "cam0" / "data").glob("*.png"))), cv2.IMREAD_GRAYSCALE)
    assert img.std() > 10  # textured walls in view, nothing left black
    assert np.mean(img == 0) < 0.01


def test_texture_dir_and_exposure_noise(tmp_path, capsys, shared_dir):
    tex = tmp_path / "tex"
    tex.mkdir()
    rng = np.random.default_rng(0)
    for i in range(2):
        cv2.imwrite(str(tex / f"t{i}.png"), rng.integers(0, 255, (64, 80), dtype=np.uint8))
    out = tmp_path / "r"
    assert main(["render", "--duration", "1", "--cam-rate", "10", "--texture-dir", str(tex), "--exposure-noise",
                 "--sensor-noise", "0", "--out", str(out), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["textures"] == 2
    seq = load_rendered(out)
    assert np.std(seq.gains) > 0.01 and np.all(seq.gains > 0)
    # The gain scales the radiance above the black level, frame by frame.
    k = int(np.argmax(np.abs(seq.gains[:, 0] - 1.0)))
    plain = dataclasses.replace(seq, gains=np.ones_like(seq.gains))
    a, b = seq.image(k, 0).astype(float), plain.image(k, 0).astype(float)
    black = 255 * 0.08
    sel = (b > black + 20) & (b < 230) & (a < 250)
    assert np.median((a[sel] - black) / (b[sel] - black)) == pytest.approx(seq.gains[k, 0], rel=0.02)
    empty = tmp_path / "empty"
    empty.mkdir()
    assert main(["render", "--duration", "1", "--texture-dir", str(empty), "--out", str(tmp_path / "x")]) == 2
    assert "holds no image" in capsys.readouterr().err
