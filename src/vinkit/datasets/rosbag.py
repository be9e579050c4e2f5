"""ROS1 ``.bag`` files and ROS2 bags (folder with ``metadata.yaml``, or its ``.db3``/``.mcap``)
read through `rosbags <https://gitlab.com/ternaris/rosbags>`_ and written as an EuRoC ASL folder.

Topics: one ``sensor_msgs/Imu`` topic and up to ``cam0, cam1, ...`` image topics
(``sensor_msgs/Image`` in ``mono8``/``mono16``/``bgr8``/``rgb8``/``bgra8``/``rgba8``, or
``sensor_msgs/CompressedImage``), auto-detected (the only IMU topic; image topics in name order) or
named by the caller. Times are the message header stamps [ns] (the sensor clock, as the EuRoC CSVs),
else the bag's receive time, with a warning.

A bag carries no camera-IMU extrinsics and no noise model: the camera calibration comes from the
caller (e.g. a Kalibr ``camchain.yaml``, :func:`vinkit.datasets.kalibr.read_camchain`) and the IMU
noise from a Kalibr ``imu.yaml`` or, failing that, the EuRoC VI-Sensor defaults (with a warning).
Images are decoded and stored as lossless PNG, so a bag made from an EuRoC folder gives back the
same pixels.
"""

from __future__ import annotations

import atexit
import shutil
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from vinkit.datasets.euroc import (
    EurocDataset,
    load_euroc,
    write_camera_yaml,
    write_imu_csv,
    write_imu_yaml,
)
from vinkit.datasets.types import ImuData, ns_to_s
from vinkit.errors import VinkitError
from vinkit.sensors import EUROC_IMU_NOISE, CameraCalibration, ImuNoise

IMU_TYPE = "sensor_msgs/msg/Imu"
IMAGE_TYPES = ("sensor_msgs/msg/Image", "sensor_msgs/msg/CompressedImage")
_BAG_SUFFIXES = (".bag", ".db3", ".mcap")


def is_bag(path: str | Path) -> bool:
    """True for a ROS1 ``.bag``, a ROS2 ``.db3``/``.mcap`` file or a ROS2 bag folder."""
    p = Path(path)
    return (p.is_file() and p.suffix in _BAG_SUFFIXES) or (p.is_dir() and (p / "metadata.yaml").is_file())


@dataclass(frozen=True)
class BagTopic:
    """One topic of a bag: name, ROS message type and number of messages."""

    topic: str
    msgtype: str
    count: int


@dataclass
class BagConversion:
    """What :func:`bag_to_euroc` wrote: the folder, the topics used and any warnings."""

    out: Path
    imu_topic: str
    cam_topics: list[str]
    imu_samples: int
    frames: list[int]
    warnings: list[str] = field(default_factory=list)

    def to_dict(self) -> dict:
        return {"out": str(self.out), "imu_topic": self.imu_topic, "cam_topics": self.cam_topics,
                "imu_samples": self.imu_samples, "frames": self.frames, "warnings": self.warnings}


def _reader(path: Path):
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    # A ROS2 bag written as a single file is opened through its folder.
    paths = [path.parent] if path.suffix in (".db3", ".mcap") else [path]
    try:
        reader = AnyReader(paths, default_typestore=get_typestore(Stores.LATEST))
        reader.open()
    except Exception as exc:  # rosbags raises its own error classes for every malformed bag
        raise VinkitError(f"not a readable ROS bag: {exc}", source=path) from exc
    return reader


def _topics(reader) -> list[BagTopic]:
    counts: dict[tuple[str, str], int] = {}
    for c in reader.connections:
        counts[(c.topic, c.msgtype)] = counts.get((c.topic, c.msgtype), 0) + c.msgcount
    return [BagTopic(t, m, n) for (t, m), n in sorted(counts.items())]


def bag_topics(path: str | Path) -> list[BagTopic]:
    """Every topic of the bag at ``path`` with its message type and count."""
    reader = _reader(Path(path))
    try:
        return _topics(reader)
    finally:
        reader.close()


def select_topics(topics: list[BagTopic], imu_topic: str | None, cam_topics: list[str] | None,
                  source: Path) -> tuple[str, list[str]]:
    """The IMU topic and the camera topics (``cam0`` first) to read; raises naming what is there."""
    listing = ", ".join(f"{t.topic} ({t.msgtype}, {t.count})" for t in topics) or "none"
    by_name = {t.topic: t for t in topics}
    imus = [t.topic for t in topics if t.msgtype == IMU_TYPE]
    if imu_topic is None:
        if len(imus) != 1:
            raise VinkitError(f"{len(imus)} sensor_msgs/Imu topics; name one with --imu-topic "
                              f"(topics: {listing})", source=source)
        imu_topic = imus[0]
    elif by_name.get(imu_topic) is None or by_name[imu_topic].msgtype != IMU_TYPE:
        raise VinkitError(f"--imu-topic {imu_topic}: no sensor_msgs/Imu topic of that name (topics: {listing})",
                          source=source)
    if cam_topics is None:
        cam_topics = [t.topic for t in topics if t.msgtype in IMAGE_TYPES]
    for name in cam_topics:
        if by_name.get(name) is None or by_name[name].msgtype not in IMAGE_TYPES:
            raise VinkitError(f"--cam-topic {name}: no image topic of that name (topics: {listing})", source=source)
    if len(set(cam_topics)) != len(cam_topics):
        raise VinkitError(f"camera topics repeat: {cam_topics}", source=source)
    return imu_topic, list(cam_topics)


def _messages(reader, connections, source: Path):
    """``(connection, bag time [ns], message, header stamp [ns])`` in bag-time order; a corrupt
    record or message is a :class:`VinkitError` (rosbags raises a different error class for every
    kind of damage)."""
    it = reader.messages(connections=connections)
    while True:
        try:
            conn, t_bag, raw = next(it)
        except StopIteration:
            return
        except Exception as exc:
            raise VinkitError(f"corrupt bag record: {exc}", source=source) from exc
        try:
            msg = reader.deserialize(raw, conn.msgtype)
            stamp = int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)
        except Exception as exc:
            raise VinkitError(f"{conn.topic}: corrupt {conn.msgtype} message at bag time {t_bag} ns: {exc}",
                              source=source) from exc
        yield conn, t_bag, msg, stamp


def decode_image(msg, topic: str) -> np.ndarray:
    """A ``sensor_msgs/Image`` or ``CompressedImage`` as a grayscale uint8 array."""
    import cv2

    if hasattr(msg, "format"):  # CompressedImage
        img = cv2.imdecode(np.frombuffer(msg.data, np.uint8), cv2.IMREAD_GRAYSCALE)
        if img is None:
            raise VinkitError(f"{topic}: compressed image ({msg.format!r}) could not be decoded")
        return img
    enc = msg.encoding.lower()
    channels = {"mono8": 1, "8uc1": 1, "mono16": 1, "16uc1": 1, "bgr8": 3, "rgb8": 3, "bgra8": 4, "rgba8": 4}
    if enc not in channels:
        raise VinkitError(f"{topic}: image encoding {msg.encoding!r} not supported (expected one of "
                          f"{', '.join(sorted(channels))})")
    dtype = np.dtype(">u2" if msg.is_bigendian else "<u2") if "16" in enc else np.dtype(np.uint8)
    h, w, n = int(msg.height), int(msg.width), channels[enc]
    row = w * n * dtype.itemsize
    if int(msg.step) < row or len(msg.data) < int(msg.step) * h:
        raise VinkitError(f"{topic}: image of {w}x{h} {msg.encoding} needs {row * h} bytes, "
                          f"the message has {len(msg.data)} (step {msg.step})")
    rows = np.frombuffer(bytes(msg.data), np.uint8).reshape(h, int(msg.step))[:, :row]
    img = rows.copy().view(dtype).reshape((h, w, n) if n > 1 else (h, w))
    if dtype.itemsize == 2:
        return (img >> 8).astype(np.uint8)
    code = {"bgr8": cv2.COLOR_BGR2GRAY, "rgb8": cv2.COLOR_RGB2GRAY, "bgra8": cv2.COLOR_BGRA2GRAY,
            "rgba8": cv2.COLOR_RGBA2GRAY}.get(enc)
    return cv2.cvtColor(img, code) if code is not None else img


def bag_to_euroc(
    path: str | Path, out: str | Path, imu_topic: str | None = None, cam_topics: list[str] | None = None,
    calibs: list[CameraCalibration] | None = None, imu_noise: ImuNoise | None = None,
    image_format: str = "png",
) -> BagConversion:
    """Write the bag at ``path`` as the EuRoC folder ``out/mav0`` (imu0, cam0, cam1, ...).

    ``calibs`` (one per camera topic, in order) become each camera's ``sensor.yaml``; without them
    the cameras get frame lists and PNGs but no ``sensor.yaml`` (enough for ``vinkit info``, not for
    tracking). ``imu_noise`` goes into ``imu0/sensor.yaml`` (default: EuRoC VI-Sensor, with a
    warning), the rate is the measured one. ``image_format``: ``png`` (the EuRoC layout) or ``pgm``
    (uncompressed, several times faster to write; what :func:`load_bag`'s temporary copy uses).
    """
    if image_format not in ("png", "pgm"):
        raise VinkitError(f"image_format must be 'png' or 'pgm', got {image_format!r}")
    import cv2

    path, mav0 = Path(path), Path(out) / "mav0"
    reader = _reader(path)
    try:
        imu_topic, cam_topics = select_topics(_topics(reader), imu_topic, cam_topics, path)
        if calibs is not None and len(calibs) < len(cam_topics):
            raise VinkitError(f"the calibration has {len(calibs)} camera(s), the bag {len(cam_topics)} image "
                              f"topics ({', '.join(cam_topics)}); name them with --cam-topic", source=path)
        warnings: list[str] = []
        cam_dirs = [mav0 / f"cam{i}" for i in range(len(cam_topics))]
        for d in [mav0 / "imu0"] + [d / "data" for d in cam_dirs]:
            d.mkdir(parents=True, exist_ok=True)
        imu_rows: list[tuple[int, list[float]]] = []
        frames: list[list[tuple[int, str]]] = [[] for _ in cam_topics]
        sizes: list[set] = [set() for _ in cam_topics]
        unstamped = set()
        wanted = [c for c in reader.connections if c.topic in (imu_topic, *cam_topics)]
        for conn, t_bag, msg, t_ns in _messages(reader, wanted, path):
            if t_ns == 0:  # a driver that never fills the header
                t_ns = t_bag
                unstamped.add(conn.topic)
            if conn.topic == imu_topic:
                w, a = msg.angular_velocity, msg.linear_acceleration
                imu_rows.append((t_ns, [w.x, w.y, w.z, a.x, a.y, a.z]))
                continue
            i = cam_topics.index(conn.topic)
            img = decode_image(msg, conn.topic)
            sizes[i].add(img.shape)
            name = f"{t_ns}.{image_format}"
            cv2.imwrite(str(cam_dirs[i] / "data" / name), img)
            frames[i].append((t_ns, name))
    finally:
        reader.close()
    warnings += [f"{t}: header stamps are zero; the bag's receive times were used" for t in sorted(unstamped)]
    if len(imu_rows) < 2:
        raise VinkitError(f"{imu_topic}: {len(imu_rows)} IMU message(s); at least 2 needed", source=path)
    _write_imu(mav0 / "imu0", imu_rows, imu_noise, warnings, path)
    for i, (d, rows) in enumerate(zip(cam_dirs, frames, strict=True)):
        if len(sizes[i]) > 1:
            raise VinkitError(f"{cam_topics[i]}: images of different sizes {sorted(sizes[i])}", source=path)
        rows.sort()
        (d / "data.csv").write_text("#timestamp [ns],filename\n" + "".join(f"{t},{n}\n" for t, n in rows))
        if calibs is not None:
            write_camera_yaml(d / "sensor.yaml", calibs[i], comment=f"{cam_topics[i]} of {path.name}")
    return BagConversion(Path(out), imu_topic, cam_topics, len(imu_rows), [len(r) for r in frames], warnings)


def _write_imu(folder: Path, rows: list[tuple[int, list[float]]], noise: ImuNoise | None,
               warnings: list[str], source: Path) -> None:
    rows.sort(key=lambda r: r[0])
    t_ns = np.array([t for t, _ in rows], dtype=np.int64)
    if np.any(np.diff(t_ns) <= 0):
        k = int(np.flatnonzero(np.diff(t_ns) <= 0)[0]) + 1
        raise VinkitError(f"IMU stamp {t_ns[k]} ns repeats; IMU stamps must be strictly increasing", source=source)
    vals = np.array([v for _, v in rows], dtype=np.float64)
    imu = ImuData(ns_to_s(t_ns, int(t_ns[0])), vals[:, :3], vals[:, 3:], int(t_ns[0]))
    write_imu_csv(folder / "data.csv", imu)
    if noise is None:
        warnings.append("the bag has no IMU noise model: EuRoC VI-Sensor densities used (pass a Kalibr "
                        "imu.yaml with --imu-calib)")
    rate = 1e9 / float(np.median(np.diff(t_ns)))
    write_imu_yaml(folder / "sensor.yaml", noise or EUROC_IMU_NOISE, rate, comment=f"from {source.name}")


_extracted: list[Path] = []


@atexit.register
def _remove_extracted() -> None:
    for d in _extracted:
        shutil.rmtree(d, ignore_errors=True)


def load_bag(
    path: str | Path, imu_topic: str | None = None, cam_topics: list[str] | None = None,
    calibs: list[CameraCalibration] | None = None, imu_noise: ImuNoise | None = None,
    require_calibration: bool = True,
) -> EurocDataset:
    """A bag as an :class:`EurocDataset`, extracted into a temporary folder removed at exit.

    ``require_calibration``: raise unless ``calibs`` are given (everything that tracks or estimates
    needs them; ``vinkit info`` does not). The dataset's ``root`` is the bag itself.
    """
    path = Path(path)
    if require_calibration and calibs is None:
        raise VinkitError("a ROS bag carries no camera-IMU calibration: pass a Kalibr camchain.yaml "
                          "with --calib", source=path)
    tmp = Path(tempfile.mkdtemp(prefix="vinkit-bag-"))
    _extracted.append(tmp)
    conv = bag_to_euroc(path, tmp, imu_topic, cam_topics, calibs, imu_noise, image_format="pgm")
    ds = load_euroc(tmp, require_calibration=calibs is not None)
    ds.root = path
    ds.warnings = conv.warnings + ds.warnings
    return ds
