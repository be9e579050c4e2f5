"""Rendered recordings in the EuRoC layout: stereo images, IMU and ground truth along a real path.

Written under ``DIR``, readable by every ``vinkit`` command that takes an EuRoC folder::

    DIR/mav0/cam0|cam1/data/<t_ns>.png, data.csv, sensor.yaml   images and the calibration used
    DIR/mav0/cam0|cam1/depth/<t_ns>.png                         with ``depth``: z_C [mm], uint16 (0: none)
    DIR/mav0/imu0/data.csv, sensor.yaml                         the simulator's IMU (same presets)
    DIR/mav0/state_groundtruth_estimate0/data.csv               true state at every IMU sample
    DIR/scene.yaml                                              the scene (``--scene`` format)
    DIR/render.yaml                                             every RenderConfig field + what was made
    DIR/mav0/calib_truth.yaml, camchain_truth.yaml              with ``calib_error``: the true calibration

With ``calib_error`` the images are rendered with the true calibration and the files report a
perturbed one (:mod:`vinkit.sim.calib_error`): ``sensor.yaml``, and frame timestamps (``data.csv``,
image names, ``--landmarks-out``) ``t_written = t_true - td``.

No ``features.csv`` is written: ``vinkit track`` / ``vinkit run`` get their tracks from the images.
The trajectory and the IMU samples are those of ``vinkit simulate`` with the same trajectory,
duration, rates, noise and seed (the same random streams, ``SeedSequence(seed)`` children 0 and
1), so a rendered sequence and a features-only simulation of it differ only in where the tracks
come from.

Image formation, per camera and frame ``k`` (timestamp = middle of the exposure):
``DN = 255 (0.08 + 0.85 g_k L) + n``, rounded and clipped to ``uint8``, with ``L`` the rendered
radiance in [0, 1] (the mean over ``blur_samples`` poses spread over ``exposure_s`` with
``blur``), ``g_k`` the exposure gain (1, or an AR(1) random walk in log gain with
``exposure_noise``) and ``n`` white sensor noise of ``sensor_noise`` DN. Frame ``k``'s noise is
drawn from its own seeded stream, so any frame can be rendered again alone, bit for bit.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import yaml

from vinkit.datasets import GroundTruth, ImuData, s_to_ns, write_camera_yaml
from vinkit.datasets.shared import shared_dir
from vinkit.errors import VinkitError
from vinkit.geometry.so3 import Array
from vinkit.render.raster import expose
from vinkit.render.renderer import Renderer
from vinkit.render.scene import SCENE_NAMES, Scene, load_scene, make_scene, scene_to_dict
from vinkit.render.texture import TextureAtlas, default_textures
from vinkit.sensors import CameraCalibration
from vinkit.sim.calib_error import (
    AppliedCalibError,
    draw_calib_error,
    parse_calib_error,
    write_calib_truth,
)
from vinkit.sim.dataset import (
    SimConfig,
    config_section,
    simulate_motion,
    typed_fields,
    write_inertial,
)
from vinkit.sim.presets import camera_preset, imu_noise_preset
from vinkit.sim.trajectory import Trajectory, check_positive

#: Black level and contrast of the image formation (module docstring).
_BLACK, _CONTRAST = 0.08, 0.85
#: Log-gain random walk of ``exposure_noise``: per-frame step std and pull back to 1.
_GAIN_STEP, _GAIN_PULL = 0.03, 0.05


@dataclass
class RenderConfig:
    """Every parameter of a rendered recording (units: s, Hz, m, DN as named).

    Attributes:
        trajectory: a TUM-like pose file, a shared trajectory's name (``udel_gore``) or one of the
            simulator's named motions; ``duration``, ``t_offset`` [s], ``knot_dt`` [s] as in
            :class:`vinkit.sim.SimConfig`.
        cam_rate, imu_rate: [Hz].
        noise: IMU noise preset (``euroc``, ``xsens``, ``none``); ``random_walk`` of the biases.
        scene: ``room``, ``corridor``, ``boxes`` or a scene YAML file; ``texture_dir``: images to
            texture it with instead of the EuRoC frames and procedural patterns.
        cameras: camera rig preset (``euroc``: the real VI-Sensor cam0/cam1 calibration);
            ``stereo`` keeps cam1.
        sensor_noise: white image noise [DN]; the default 1.8 DN is what two consecutive frames of
            the real static EuRoC V1_01 start differ by (std of the difference / sqrt 2, cam0
            frames 10 and 11); ``exposure_noise``: gain changes between frames;
            ``blur``: motion blur over ``exposure_s`` [s] from ``blur_samples`` poses.
        calib_error: a :func:`~vinkit.sim.calib_error.parse_calib_error` spec
            (``"rot=2deg,trans=3cm,focal=1%,td=8ms"``) of the error of the calibration written vs
            the one rendered with (None: none); the same seed draws the same error as ``vinkit simulate``.
        seed: root seed of every random draw (trajectory, IMU, scene looks, image noise).
    """

    trajectory: str = "euroc_V1_01_easy"
    duration: float = 30.0
    t_offset: float = 0.0
    knot_dt: float = 0.1
    cam_rate: float = 20.0
    imu_rate: float = 200.0
    noise: str = "euroc"
    random_walk: bool = True
    scene: str = "room"
    texture_dir: str | None = None
    cameras: str = "euroc"
    stereo: bool = True
    sensor_noise: float = 1.8
    exposure_noise: bool = False
    blur: bool = False
    exposure_s: float = 0.005
    blur_samples: int = 5
    calib_error: str | None = None
    seed: int = 0

    def __post_init__(self) -> None:
        for name in ("duration", "cam_rate", "imu_rate", "knot_dt", "exposure_s"):
            check_positive(getattr(self, name), name)
        if not (np.isfinite(self.sensor_noise) and self.sensor_noise >= 0):
            raise VinkitError(f"expected a noise std >= 0 [DN], got {self.sensor_noise!r}", source="sensor_noise")
        if int(self.blur_samples) != self.blur_samples or self.blur_samples < 2:
            raise VinkitError(f"expected a whole number >= 2, got {self.blur_samples!r}", source="blur_samples")
        if int(self.seed) != self.seed:
            raise VinkitError(f"expected an integer seed, got {self.seed!r}", source="seed")
        imu_noise_preset(self.noise)
        camera_preset(self.cameras)
        if self.scene not in SCENE_NAMES and not Path(self.scene).is_file():
            raise VinkitError(f"unknown scene {self.scene!r}; expected one of {list(SCENE_NAMES)} or a "
                              "scene YAML file", source="--scene")
        if self.texture_dir is not None and not Path(self.texture_dir).is_dir():
            raise VinkitError("not a folder", source=f"--texture-dir {self.texture_dir}")
        if self.calib_error is not None:
            parse_calib_error(self.calib_error, source="calib_error")

    def sim_config(self) -> SimConfig:
        """The :class:`~vinkit.sim.SimConfig` whose trajectory and IMU samples this recording shares."""
        return SimConfig(trajectory=self.trajectory, duration=self.duration, t_offset=self.t_offset,
                         knot_dt=self.knot_dt, imu_rate=self.imu_rate, cam_rate=self.cam_rate,
                         noise=self.noise, random_walk=self.random_walk, cameras=self.cameras,
                         stereo=self.stereo, seed=self.seed)

    def to_dict(self) -> dict:
        """Plain-Python dict of every field, as written to ``render.yaml``."""
        return dataclasses.asdict(self)

    @classmethod
    def from_yaml(cls, path: str | Path) -> RenderConfig:
        """Config recorded in a ``render.yaml`` written by :func:`render_dataset`."""
        data = config_section(path, "render.yaml")
        unknown = sorted(set(data) - {f.name for f in dataclasses.fields(cls)})
        if unknown:
            raise VinkitError(f"unknown RenderConfig fields {unknown}", source=path)
        return cls(**typed_fields(cls, data, path))


@dataclass
class RenderedSequence:
    """Everything a recording is made of, before any image is written (:func:`prepare`).

    Attributes:
        config: the parameters.
        trajectory: true motion (times relative to ``trajectory.t_origin_ns``).
        imu, ground_truth: the simulated IMU and the true state at its samples.
        scene, renderer: the scene and its renderer for ``calibs``.
        frame_t: (K,) true frame times [s] (middle of the exposure).
        gains: (K, C) exposure gain of every frame and camera.
        calib_error: the calibration error of the files (None: they report ``calibs``, the true one).
    """

    config: RenderConfig
    trajectory: Trajectory
    imu: ImuData
    ground_truth: GroundTruth
    scene: Scene
    renderer: Renderer
    calibs: list[CameraCalibration]
    frame_t: Array
    gains: Array
    calib_error: AppliedCalibError | None = None

    @property
    def frame_ns(self) -> np.ndarray:
        """Absolute frame timestamps as written [ns] (the true ones minus ``calib_error``'s td)."""
        td_ns = 0 if self.calib_error is None else self.calib_error.td_ns
        return s_to_ns(self.frame_t, self.trajectory.t_origin_ns) - np.int64(td_ns)

    @property
    def reported_calibs(self) -> list[CameraCalibration]:
        """The calibrations written to ``sensor.yaml`` (``calibs`` perturbed by ``calib_error``)."""
        return self.calibs if self.calib_error is None else self.calib_error.reported(self.calibs)

    def camera_pose(self, cam: int, t: float) -> tuple[Array, Array]:
        """True ``(R_WC, p_WC)`` of camera ``cam`` at time ``t`` [s]."""
        st = self.trajectory.state(np.clip(t, self.trajectory.t_start, self.trajectory.t_end))
        return self.renderer.camera_pose(cam, st.R_WB[0], st.p_W[0])

    def radiance(self, k: int, cam: int) -> Array:
        """Rendered radiance (H, W) of frame ``k``, motion-blurred when ``config.blur``."""
        cfg = self.config
        t = self.frame_t[k]
        times = t + cfg.exposure_s * (np.linspace(0.0, 1.0, cfg.blur_samples) - 0.5) if cfg.blur else [t]
        out = None
        for ti in times:
            img = self.renderer.render(cam, *self.camera_pose(cam, ti))
            out = img if out is None else out + img
        return out / len(times)

    def depth_mm(self, k: int, cam: int) -> np.ndarray:
        """Depth map of frame ``k`` (mid-exposure pose) as ``uint16`` millimetres, 0 where nothing
        is seen or beyond 65.535 m."""
        z = self.renderer.depth(cam, *self.camera_pose(cam, self.frame_t[k]))
        mm = np.where(np.isfinite(z) & (z < 65.5345), np.rint(z * 1e3), 0.0)
        return mm.astype(np.uint16)

    def image(self, k: int, cam: int) -> np.ndarray:
        """The ``uint8`` image of frame ``k``, camera ``cam`` (module docstring); deterministic."""
        L = self.radiance(k, cam)
        sigma = float(self.config.sensor_noise)
        noise = L  # not read when sigma is 0
        if sigma > 0:
            rng = np.random.default_rng((int(self.config.seed), 4, int(k), int(cam)))
            noise = rng.standard_normal(L.shape, dtype=np.float32)
        out = np.empty(L.shape, np.uint8)
        expose(L, 255.0 * _BLACK, 255.0 * _CONTRAST * float(self.gains[k, cam]), noise, sigma, out)
        return out


def prepare(config: RenderConfig, scene_file: str | Path | None = None) -> RenderedSequence:
    """Trajectory, IMU, scene and renderer of ``config`` (no image yet); checks that the path stays
    inside the scene. ``scene_file`` overrides ``config.scene`` (a recording's own ``scene.yaml``)."""
    traj, imu, gt = simulate_motion(config.sim_config())
    _, _, _, look_seed, gain_seed = np.random.SeedSequence(config.seed).spawn(5)
    frame_t = traj.sample_times(config.cam_rate)
    p_path = traj.state(traj.sample_times(10.0)).p_W
    rig = camera_preset(config.cameras)
    calibs = [dataclasses.replace(c, rate_hz=float(config.cam_rate)) for c in (rig if config.stereo else rig[:1])]
    textures = default_textures(shared_dir(), int(look_seed.generate_state(1)[0]), texture_dir=config.texture_dir)
    source = scene_file or (config.scene if config.scene not in SCENE_NAMES else None)
    if source is not None:
        scene = load_scene(source, p_path, config.seed, len(textures))
    else:
        scene = make_scene(config.scene, p_path, config.seed, len(textures))
    st = traj.state(frame_t)
    cams = np.vstack([st.p_W + st.R_WB @ np.asarray(c.T_BS)[:3, 3] for c in calibs])
    scene.check_path(np.vstack([p_path, cams]), np.concatenate([traj.sample_times(10.0)] + [frame_t] * len(calibs)))
    gains = np.ones((len(frame_t), len(calibs)))
    if config.exposure_noise:
        rng = np.random.default_rng(gain_seed)
        log_g = np.zeros(len(calibs))
        for k in range(len(frame_t)):
            log_g = (1.0 - _GAIN_PULL) * log_g + _GAIN_STEP * rng.standard_normal(len(calibs))
            gains[k] = np.exp(log_g)
    renderer = Renderer(scene, TextureAtlas.build(textures), calibs)
    applied = (None if config.calib_error is None
               else draw_calib_error(config.calib_error, len(calibs), config.seed))
    return RenderedSequence(config, traj, imu, gt, scene, renderer, calibs, frame_t, gains, applied)


def load_rendered(folder: str | Path) -> RenderedSequence:
    """The :class:`RenderedSequence` of a folder written by :func:`render_dataset` (its own
    ``render.yaml`` and ``scene.yaml``): what a tracker is scored against."""
    folder = Path(folder)
    return prepare(RenderConfig.from_yaml(folder / "render.yaml"), folder / "scene.yaml")


def corner_projections(seq: RenderedSequence) -> list[tuple[int, int, int, float, float, Array]]:
    """True projections of the scene's corners (:meth:`Scene.corner_points`) in every frame and
    camera where they are seen: rows ``(t_ns, cam, corner_id, u, v, P_W)``."""
    corners = seq.scene.corner_points()
    rows = []
    for k, t_ns in enumerate(seq.frame_ns):
        for c in range(len(seq.calibs)):
            uv, ok = seq.renderer.project_visible(c, *seq.camera_pose(c, seq.frame_t[k]), corners)
            rows += [(int(t_ns), c, int(i), float(uv[i, 0]), float(uv[i, 1]), corners[i]) for i in np.flatnonzero(ok)]
    return rows


def render_dataset(config: RenderConfig, out_dir: str | Path, landmarks_out: str | Path | None = None,
                   on_frame: Callable[[int, int], None] | None = None, depth: bool = False) -> dict:
    """Render ``config`` into ``out_dir`` (module docstring); returns a summary (frames, time spent
    rendering [s]). ``on_frame(k, K)`` is called after each frame; ``depth`` also writes the
    depth maps."""
    import time

    seq = prepare(config)
    out = Path(out_dir)
    mav0 = out / "mav0"
    write_inertial(mav0, seq.imu, seq.ground_truth, config.noise, config.imu_rate)
    frame_ns = seq.frame_ns
    if seq.calib_error is not None:
        write_calib_truth(mav0, seq.calibs, seq.calib_error)
    for c, calib in enumerate(seq.reported_calibs):
        cam = mav0 / f"cam{c}"
        (cam / "data").mkdir(parents=True, exist_ok=True)
        if depth:
            (cam / "depth").mkdir(exist_ok=True)
        write_camera_yaml(cam / "sensor.yaml", calib, comment=f"vinkit render ({config.cameras} camera)")
        (cam / "data.csv").write_text("#timestamp [ns],filename\n" + "".join(f"{t},{t}.png\n" for t in frame_ns))
    (out / "scene.yaml").write_text(yaml.safe_dump(scene_to_dict(seq.scene), sort_keys=False))
    t_render = 0.0
    png = [cv2.IMWRITE_PNG_COMPRESSION, 1]

    def write(path: Path, img: np.ndarray) -> None:
        if not cv2.imwrite(str(path), img, png):
            raise VinkitError("cannot write the image", source=path)

    # PNG encoding (OpenCV, GIL released) of frame k overlaps the rendering of frame k + 1.
    with ThreadPoolExecutor(max_workers=1) as pool:
        pending = []
        for k, t_ns in enumerate(frame_ns):
            for c in range(len(seq.calibs)):
                tic = time.perf_counter()
                img = seq.image(k, c)
                t_render += time.perf_counter() - tic
                pending.append(pool.submit(write, mav0 / f"cam{c}" / "data" / f"{t_ns}.png", img))
                if depth:
                    pending.append(pool.submit(write, mav0 / f"cam{c}" / "depth" / f"{t_ns}.png", seq.depth_mm(k, c)))
            while len(pending) > 8:
                pending.pop(0).result()
            if on_frame is not None:
                on_frame(k, len(frame_ns))
        for f in pending:
            f.result()
    n_corners = 0
    if landmarks_out is not None:
        rows = corner_projections(seq)
        n_corners = len(rows)
        with Path(landmarks_out).open("w") as fh:
            fh.write("timestamp_ns,cam_id,corner_id,u,v,x,y,z\n")
            for t_ns, c, i, u, v, P in rows:
                fh.write(f"{t_ns},{c},{i},{u:.17g},{v:.17g},{P[0]:.17g},{P[1]:.17g},{P[2]:.17g}\n")
    summary = {
        "config": config.to_dict(), "t_origin_ns": int(seq.trajectory.t_origin_ns),
        "t_start": float(seq.trajectory.t_start), "t_end": float(seq.trajectory.t_end),
        "frames": len(frame_ns), "cameras": len(seq.calibs), "imu_samples": len(seq.imu),
        "quads": len(seq.scene.quads), "textures": seq.scene.n_textures,
        "corner_observations": n_corners, "render_s": t_render,
    }
    (out / "render.yaml").write_text(yaml.safe_dump(summary, sort_keys=False))
    return summary
