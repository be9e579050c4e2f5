"""Rendered stereo pairs with exact relative poses for the direct-alignment tests."""

from __future__ import annotations

import dataclasses

import numpy as np

from vinkit.datasets.shared import shared_dir
from vinkit.geometry import Exp
from vinkit.render import Renderer, TextureAtlas, default_textures, make_scene
from vinkit.sim.presets import EUROC_CAM0, EUROC_CAM1
from vinkit.vision.camera import CameraModel

#: Image formation of the rendered recordings (vinkit.render.sequence): DN = 255 (0.08 + 0.85 L) + n.
SENSOR_NOISE = 1.8


def half_res(calib):
    """A EuRoC camera at half resolution (same lens, same extrinsics): keeps the tests fast."""
    fu, fv, cu, cv = calib.intrinsics
    return dataclasses.replace(calib, intrinsics=(fu / 2, fv / 2, (cu + 0.5) / 2 - 0.5, (cv + 0.5) / 2 - 0.5),
                               resolution=(calib.resolution[0] // 2, calib.resolution[1] // 2))


def make_renderer(seed: int = 0, scene: str = "corridor", full: bool = False) -> Renderer:
    """EuRoC stereo rig (half resolution unless ``full``) in a textured corridor around a 2 m x 1 m area."""
    p = np.array([[0.0, 0.0, 1.0], [2.0, 1.0, 1.5], [0.0, 1.0, 1.2], [2.0, 0.0, 1.0]])
    sc = make_scene(scene, p, seed=seed, n_textures=8)
    atlas = TextureAtlas.build(default_textures(shared_dir(), seed))
    cams = [EUROC_CAM0, EUROC_CAM1] if full else [half_res(EUROC_CAM0), half_res(EUROC_CAM1)]
    return Renderer(sc, atlas, cams)


def models(renderer: Renderer) -> tuple[CameraModel, CameraModel]:
    return renderer.cams[0].model, renderer.cams[1].model


def expose(radiance: np.ndarray, rng: np.random.Generator, sigma: float = SENSOR_NOISE) -> np.ndarray:
    """8-bit image of a radiance image, as the rendered recordings form it."""
    dn = 255.0 * (0.08 + 0.85 * radiance) + rng.normal(0.0, sigma, radiance.shape)
    return np.clip(np.rint(dn), 0, 255).astype(np.uint8)


def body_pose(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """A random body pose inside the corridor, camera looking roughly horizontal."""
    yaw = rng.uniform(-np.pi, np.pi)
    # EuRoC's body frame has x up and the cameras look along body z: yaw about world z.
    R_WB = Exp(np.array([0.0, 0.0, yaw])) @ np.array([[0.0, 0.0, 1.0], [0.0, -1.0, 0.0], [1.0, 0.0, 0.0]]).T
    R_WB = R_WB @ Exp(rng.normal(0.0, 0.1, 3))
    p_WB = np.array([rng.uniform(0.0, 2.0), rng.uniform(0.0, 1.0), rng.uniform(1.0, 1.5)])
    return R_WB, p_WB


def stereo_images(renderer: Renderer, R_WB: np.ndarray, p_WB: np.ndarray, rng: np.random.Generator):
    """Noisy left and right 8-bit images at body pose ``(R_WB, p_WB)``."""
    out = []
    for cam in (0, 1):
        R_WC, p_WC = renderer.camera_pose(cam, R_WB, p_WB)
        out.append(expose(renderer.render(cam, R_WC, p_WC), rng))
    return out
