"""Rendered stereo image sequences with exact ground truth (issue 14).

Layers: :mod:`.scene` (textured rectangles sized to a trajectory), :mod:`.texture` (real EuRoC
and procedural textures as mip pyramids), :mod:`.raster` (compiled ray casting and texturing),
:mod:`.renderer` (images and ground-truth correspondences of any camera pose) and
:mod:`.sequence` (whole EuRoC-layout recordings: images, IMU, ground truth).
"""

from vinkit.render.renderer import CameraRays, Renderer
from vinkit.render.scene import SCENE_NAMES, Quad, Scene, load_scene, make_scene
from vinkit.render.texture import TextureAtlas, default_textures, procedural_texture

__all__ = ["SCENE_NAMES", "CameraRays", "Quad", "Renderer", "Scene", "TextureAtlas", "default_textures",
           "load_scene", "make_scene", "procedural_texture"]
