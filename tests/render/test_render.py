"""Renderer: geometry against analytic projections, ground truth, textures, scenes, determinism."""

from __future__ import annotations

import dataclasses

import cv2
import numpy as np
import pytest
import yaml

from vinkit.errors import VinkitError
from vinkit.geometry import skew
from vinkit.render import Quad, Renderer, Scene, TextureAtlas, load_scene, make_scene
from vinkit.render.renderer import CameraRays
from vinkit.render.scene import scene_to_dict
from vinkit.render.sequence import RenderConfig, prepare
from vinkit.sim.analytic import constant_velocity
from vinkit.sim.presets import EUROC_CAM0, EUROC_CAM1, FISHEYE_CAM0
from vinkit.vision.camera import CameraModel, relative_pose

SQUARE = 64  # checker square [texels]


def _checker(size: int = 512) -> np.ndarray:
    """Checkerboard texture, blurred a little (wrapped, so every corner stays a symmetric saddle)
    as a printed target seen through real optics is: a binary one aliases at the pixel scale."""
    i = np.arange(size) // SQUARE
    board = ((i[:, None] + i[None, :]) % 2).astype(float) * 0.8 + 0.1
    tiled = cv2.GaussianBlur(np.tile(board, (3, 3)), (0, 0), 2.0)
    return tiled[size:2 * size, size:2 * size]


def _look_at(eye, target) -> tuple[np.ndarray, np.ndarray]:
    """Camera pose R_WC, p_WC looking from ``eye`` at ``target`` (camera y roughly world -z)."""
    z = np.asarray(target, float) - eye
    z /= np.linalg.norm(z)
    x = np.cross(z, [0.0, 0.0, 1.0])
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z]), np.asarray(eye, float)


@pytest.fixture(scope="module")
def checker_scene():
    texel = 0.004
    # A 2 m x 2 m checker wall in the plane x = 2, seen from the front (normal -x).
    wall = Quad(np.array([2.0, 1.0, 0.0]), np.array([0.0, -1.0, 0.0]), np.array([0.0, 0.0, 1.0]),
                (2.0, 2.0), 0, texel, (0.0, 0.0), 1.0)
    renderer = Renderer(Scene([wall]), TextureAtlas.build([_checker()]), [EUROC_CAM0, EUROC_CAM1])
    return renderer, wall


def test_checker_corners_refound_within_0_1_px_of_their_analytic_projection(checker_scene):
    """Sub-pixel corner refinement on the rendered image vs the distorted pinhole projection."""
    renderer, wall = checker_scene
    R_WC, p_WC = _look_at(np.array([0.6, 0.35, 1.2]), np.array([2.0, 0.0, 0.9]))
    img = renderer.render(0, R_WC, p_WC)
    model = CameraModel.from_calibration(EUROC_CAM0)
    step = SQUARE * wall.texel
    corners = np.array([wall.origin + i * step * wall.e_u + j * step * wall.e_v
                        for i in range(1, 8) for j in range(1, 8)])
    uv_true = model.project((corners - p_WC) @ R_WC)
    inside = model.in_image(uv_true, border=20)
    assert inside.sum() >= 20  # corners near the border included: distortion matters there
    start = (uv_true[inside] + [0.7, -0.6]).astype(np.float32).reshape(-1, 1, 2)
    found = cv2.cornerSubPix((img * 255).astype(np.float32), start, (5, 5), (-1, -1),
                             (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 100, 1e-4)).reshape(-1, 2)
    err = np.linalg.norm(found - uv_true[inside], axis=1)
    assert np.max(err) < 0.1, err
    # The same corners without the lens model would be several pixels off near the border.
    r = np.linalg.norm(uv_true[inside] - np.asarray(EUROC_CAM0.intrinsics[2:]), axis=1)
    assert np.max(r) > 250


def test_true_stereo_correspondences_satisfy_the_epipolar_constraint(checker_scene):
    renderer, _ = checker_scene
    R_WB, p_WB = _look_at(np.array([0.5, 0.2, 1.0]), np.array([2.0, 0.1, 1.0]))
    R_WB = R_WB @ EUROC_CAM0.T_BS[:3, :3].T  # body pose whose cam0 looks at the wall
    poses = [renderer.camera_pose(c, R_WB, p_WB) for c in (0, 1)]
    rng = np.random.default_rng(3)
    uv0 = rng.uniform([0, 0], [751, 479], size=(400, 2))
    P = renderer.world_points(0, *poses[0], uv0)
    ok = np.all(np.isfinite(P), axis=1)
    uv1, seen = renderer.project_visible(1, *poses[1], P[ok])
    assert seen.sum() > 100
    m0, m1 = (CameraModel.from_calibration(c) for c in (EUROC_CAM0, EUROC_CAM1))
    x0 = m0.unproject(uv0[ok][seen])
    x1 = m1.unproject(uv1[seen])
    T = relative_pose(m0, m1)  # T_C1C0
    E = skew(T[:3, 3]) @ T[:3, :3]
    line = x0 @ E.T  # epipolar lines in cam1's normalized plane
    d = np.abs(np.sum(line * x1, axis=1)) / np.linalg.norm(line[:, :2], axis=1)
    assert np.max(d * m1.focal) < 0.05


def test_depth_map_matches_ray_casting_of_the_same_pixels(checker_scene):
    renderer, _ = checker_scene
    R_WC, p_WC = _look_at(np.array([0.5, 0.0, 1.0]), np.array([2.0, 0.0, 1.0]))
    _, depth = renderer.render(0, R_WC, p_WC, with_depth=True)
    uv = np.array([[150.0, 100.0], [376.0, 240.0], [600.0, 380.0]])
    P = renderer.world_points(0, R_WC, p_WC, uv)
    z = ((P - p_WC) @ R_WC)[:, 2]
    np.testing.assert_allclose(z, depth[uv[:, 1].astype(int), uv[:, 0].astype(int)], rtol=1e-12)
    np.testing.assert_allclose(P[:, 0], 2.0, atol=1e-12)  # on the wall


def test_occluded_points_are_not_visible():
    texel = 0.01
    front = Quad(np.array([1.0, 0.5, 0.5]), np.array([0.0, -1.0, 0.0]), np.array([0.0, 0.0, 1.0]), (1.0, 1.0), 0, texel)
    back = Quad(np.array([3.0, 2.0, -1.0]), np.array([0.0, -1.0, 0.0]), np.array([0.0, 0.0, 1.0]), (4.0, 4.0), 0, texel)
    r = Renderer(Scene([back, front]), TextureAtlas.build([_checker()]), [EUROC_CAM0])
    R_WC, p_WC = _look_at(np.array([0.0, 0.0, 1.0]), np.array([3.0, 0.0, 1.0]))
    _, seen = r.project_visible(0, R_WC, p_WC, np.array([[3.0, 0.0, 1.0], [3.0, 1.8, 1.0], [1.0, 0.0, 1.0]]))
    assert seen.tolist() == [False, True, True]


def test_mip_levels_are_2x2_means():
    tex = np.random.default_rng(0).random((64, 64))
    at = TextureAtlas.build([tex])
    l1 = at.data[at.offsets[0, 1]:at.offsets[0, 1] + 32 * 32].reshape(32, 32)
    np.testing.assert_allclose(l1, tex.reshape(32, 2, 32, 2).mean(axis=(1, 3)), atol=1e-6)


def test_room_scene_yaml_round_trip_and_path_checks(tmp_path):
    p = np.random.default_rng(1).uniform(-1, 1, (50, 3))
    scene = make_scene("boxes", p, seed=4, n_textures=5)
    assert scene.boxes and len(scene.quads) == 6 + 6 * len(scene.boxes)
    f = tmp_path / "scene.yaml"
    f.write_text(yaml.safe_dump(scene_to_dict(scene)))
    again = load_scene(f, p, seed=4, n_textures=5)
    for a, b in zip(scene.quads, again.quads, strict=True):
        np.testing.assert_array_equal(a.origin, b.origin)
        assert (a.texture, a.offset, a.albedo, a.texel) == (b.texture, b.offset, b.albedo, b.texel)
    scene.check_path(p, np.arange(50.0))
    with pytest.raises(VinkitError, match="leaves the scene"):
        scene.check_path(np.array([[0.0, 0.0, 10.0]]), np.array([2.5]))
    lo, hi = scene.boxes[0]
    with pytest.raises(VinkitError, match="passes through box 0"):
        scene.check_path(((lo + hi) / 2)[None], np.array([1.0]))
    with pytest.raises(VinkitError, match="unknown scene"):
        make_scene("kitchen", p)
    bad = tmp_path / "bad.yaml"
    bad.write_text("room: {min: [0, 0], max: [1, 1, 1]}\n")
    with pytest.raises(VinkitError, match=r"room.min: expected 3 finite numbers"):
        load_scene(bad, p)


def test_images_at_rest_are_identical_up_to_the_added_noise(shared_dir):
    seq = prepare(RenderConfig(duration=1.0, cam_rate=10.0, sensor_noise=2.0, stereo=False))
    # Replace the path by a motionless one inside the same room.
    rest = constant_velocity(duration=1.0, velocity=(0.0, 0.0, 0.0), p0=seq.trajectory.state(0.0).p_W[0])
    rest = dataclasses.replace(seq, trajectory=rest)
    a, b = rest.image(0, 0).astype(float), rest.image(5, 0).astype(float)
    np.testing.assert_array_equal(rest.image(5, 0), rest.image(5, 0))  # deterministic
    d = (a - b)[(a > 5) & (a < 250) & (b > 5) & (b < 250)]
    assert abs(d.mean()) < 0.05
    assert d.std() == pytest.approx(2.0 * np.sqrt(2.0), rel=0.05)
    quiet = dataclasses.replace(rest, config=dataclasses.replace(rest.config, sensor_noise=0.0))
    np.testing.assert_array_equal(quiet.image(0, 0), quiet.image(7, 0))
    # Motion blur at rest changes nothing.
    blurred = dataclasses.replace(quiet, config=dataclasses.replace(quiet.config, blur=True))
    np.testing.assert_allclose(blurred.radiance(3, 0), quiet.radiance(3, 0), atol=1e-6)


def test_a_lens_seeing_past_90_degrees_is_refused():
    """The ray table stores normalized coordinates, which do not exist 90 deg off the axis."""
    wide = dataclasses.replace(FISHEYE_CAM0, intrinsics=(150.0, 150.0, 255.0, 255.0))
    with pytest.raises(VinkitError, match="90 deg"):
        CameraRays.of(wide)
