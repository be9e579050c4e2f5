"""``vinkit render --calib-error``: images of the true calibration, a perturbed sensor.yaml, the truth beside."""

from __future__ import annotations

import dataclasses

import cv2
import numpy as np

from vinkit.cli.main import main
from vinkit.datasets import load_euroc, read_camera_yaml
from vinkit.geometry.so3 import Log
from vinkit.render.sequence import RenderConfig, load_rendered, prepare
from vinkit.sim.calib_error import read_calib_truth
from vinkit.sim.presets import EUROC_CAM0


def test_short_render_with_a_calibration_error(tmp_path, shared_dir, capsys):
    out = tmp_path / "r"
    spec = "rot=2deg,trans=3cm,focal=1%,td=8ms"
    assert main(["render", "--t-offset", "20", "--duration", "0.3", "--no-stereo", "--calib-error", spec,
                 "--out", str(out), "--json"]) == 0
    capsys.readouterr()
    config = RenderConfig.from_yaml(out / "render.yaml")
    assert config.calib_error == spec
    wrong = read_camera_yaml(out / "mav0/cam0/sensor.yaml")
    dR = np.asarray(EUROC_CAM0.T_BS)[:3, :3].T @ np.asarray(wrong.T_BS)[:3, :3]
    assert abs(np.linalg.norm(Log(dR)) - np.deg2rad(2.0)) < 1e-9
    assert abs(np.linalg.norm(np.asarray(wrong.T_BS)[:3, 3] - np.asarray(EUROC_CAM0.T_BS)[:3, 3]) - 0.03) < 1e-12
    assert min(abs(wrong.intrinsics[0] / EUROC_CAM0.intrinsics[0] - r) for r in (1.01, 0.99)) < 1e-12
    truth = read_calib_truth(out)
    assert truth.calibs[0].intrinsics == EUROC_CAM0.intrinsics and truth.td_ns == 8_000_000
    # Timestamps written = true - td; the images are those of the true calibration.
    seq = load_rendered(out)
    true_seq = prepare(dataclasses.replace(config, calib_error=None), out / "scene.yaml")
    np.testing.assert_array_equal(true_seq.frame_ns - seq.frame_ns, 8_000_000)
    ds = load_euroc(out)
    np.testing.assert_array_equal(ds.cameras[0].t_ns, seq.frame_ns)
    assert ds.cameras[0].calib.intrinsics == wrong.intrinsics
    k = len(seq.frame_ns) // 2
    img = cv2.imread(str(out / "mav0/cam0/data" / f"{seq.frame_ns[k]}.png"), cv2.IMREAD_UNCHANGED)
    np.testing.assert_array_equal(img, true_seq.image(k, 0))
