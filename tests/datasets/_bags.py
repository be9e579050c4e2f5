"""Write ROS1/ROS2 bags from an EuRoC folder with rosbags' own writers (test fixtures)."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from vinkit.datasets import load_euroc


def _typestore(ros1: bool):
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS1_NOETIC if ros1 else Stores.ROS2_HUMBLE)


def _header(ts, t_ns: int, frame: str):
    Header, Time = ts.types["std_msgs/msg/Header"], ts.types["builtin_interfaces/msg/Time"]
    stamp = Time(sec=int(t_ns // 1_000_000_000), nanosec=int(t_ns % 1_000_000_000))
    fields = Header.__dataclass_fields__
    return Header(seq=0, stamp=stamp, frame_id=frame) if "seq" in fields else Header(stamp=stamp, frame_id=frame)


def imu_msg(ts, t_ns: int, gyro, accel):
    Imu, V3, Q = (ts.types[k] for k in ("sensor_msgs/msg/Imu", "geometry_msgs/msg/Vector3",
                                         "geometry_msgs/msg/Quaternion"))
    zeros = np.zeros(9)
    return Imu(header=_header(ts, t_ns, "imu4"), orientation=Q(x=0.0, y=0.0, z=0.0, w=1.0),
               orientation_covariance=zeros, angular_velocity=V3(x=gyro[0], y=gyro[1], z=gyro[2]),
               angular_velocity_covariance=zeros, linear_acceleration=V3(x=accel[0], y=accel[1], z=accel[2]),
               linear_acceleration_covariance=zeros)


def image_msg(ts, t_ns: int, img: np.ndarray, encoding: str = "mono8"):
    Image = ts.types["sensor_msgs/msg/Image"]
    data = img if encoding == "mono8" else cv2.cvtColor(img, cv2.COLOR_GRAY2BGR)
    h, w = img.shape
    return Image(header=_header(ts, t_ns, "cam"), height=h, width=w, encoding=encoding, is_bigendian=0,
                 step=data.shape[1] * (data.shape[2] if data.ndim == 3 else 1), data=data.ravel())


def compressed_msg(ts, t_ns: int, img: np.ndarray):
    Compressed = ts.types["sensor_msgs/msg/CompressedImage"]
    ok, buf = cv2.imencode(".png", img)
    assert ok
    return Compressed(header=_header(ts, t_ns, "cam"), format="png", data=buf.ravel())


def write_bag(folder: Path, out: Path, ros1: bool = True, max_frames: int | None = None,
              encoding: str = "mono8", compressed: bool = False, extra_imu_topic: bool = False,
              imu_seconds: float | None = None, mcap: bool = False) -> Path:
    """Write ``folder``'s IMU (``/imu0``) and cameras (``/camN/image_raw``) as a bag at ``out``
    (ROS1, else ROS2 in SQLite or ``mcap``); ``max_frames`` per camera, ``imu_seconds`` of IMU.

    The bag time of each message is its header stamp plus 1 ms (a receive delay), so a reader that
    used bag times instead of stamps would be caught.
    """
    ds = load_euroc(folder, load_features=False)
    ts = _typestore(ros1)
    if ros1:
        from rosbags.rosbag1 import Writer
        writer = Writer(out)
    else:
        from rosbags.rosbag2 import StoragePlugin, Writer
        writer = Writer(out, version=8, storage_plugin=StoragePlugin.MCAP if mcap else StoragePlugin.SQLITE3)
    img_type = "sensor_msgs/msg/CompressedImage" if compressed else "sensor_msgs/msg/Image"
    serialize = ts.serialize_ros1 if ros1 else ts.serialize_cdr
    delay = 1_000_000
    with writer:
        kw = {} if ros1 else {"serialization_format": "cdr"}
        imu_topics = ["/imu0"] + (["/imu1"] if extra_imu_topic else [])
        imu_conns = [writer.add_connection(t, "sensor_msgs/msg/Imu", typestore=ts, **kw) for t in imu_topics]
        cam_conns = [writer.add_connection(f"/{c.name}/image_raw", img_type, typestore=ts, **kw) for c in ds.cameras]
        n_imu = len(ds.imu) if imu_seconds is None else int((ds.imu.t <= ds.imu.t[0] + imu_seconds).sum())
        events = [(int(t), 0, k) for k, t in enumerate(ds.imu.t_ns[:n_imu])]
        for i, cam in enumerate(ds.cameras):
            n = len(cam) if max_frames is None else min(max_frames, len(cam))
            events += [(int(cam.t_ns[k]), i + 1, k) for k in range(n)]
        for t_ns, src, k in sorted(events):
            if src == 0:
                data = serialize(imu_msg(ts, t_ns, ds.imu.gyro[k], ds.imu.accel[k]), "sensor_msgs/msg/Imu")
                for conn in imu_conns:
                    writer.write(conn, t_ns + delay, data)
                continue
            img = ds.cameras[src - 1].image(k)
            msg = compressed_msg(ts, t_ns, img) if compressed else image_msg(ts, t_ns, img, encoding)
            writer.write(cam_conns[src - 1], t_ns + delay, serialize(msg, img_type))
    return out
