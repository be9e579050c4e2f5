"""ROS1/ROS2 bags (written here with rosbags' own writers) read through ``vinkit info/run/convert``:
the same report and the same trajectory as the EuRoC folder they were made from."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest
from _bags import write_bag

from vinkit.cli.main import main
from vinkit.datasets import load_euroc, read_imu_csv
from vinkit.datasets.kalibr import write_camchain, write_kalibr_imu
from vinkit.datasets.rosbag import bag_topics, decode_image
from vinkit.errors import VinkitError

pytest.importorskip("rosbags")


@pytest.fixture(scope="module")
def folder(shared_dir):
    return shared_dir / "data" / "euroc_v101_start"


@pytest.fixture(scope="module")
def calib_files(folder, tmp_path_factory):
    d = tmp_path_factory.mktemp("kalibr")
    ds = load_euroc(folder)
    write_camchain(d / "camchain.yaml", [c.calib for c in ds.cameras], topics=["/cam0/image_raw", "/cam1/image_raw"])
    write_kalibr_imu(d / "imu.yaml", ds.imu_noise, ds.imu_rate_hz)
    return d / "camchain.yaml", d / "imu.yaml"


@pytest.fixture(scope="module")
def full_bag(folder, tmp_path_factory):
    return write_bag(folder, tmp_path_factory.mktemp("bag") / "v101_start.bag")


@pytest.fixture(scope="module")
def small_bag(folder, tmp_path_factory):
    """1 s of IMU, 3 frames per camera, and a second IMU topic."""
    return write_bag(folder, tmp_path_factory.mktemp("small") / "small.bag", max_frames=3, imu_seconds=1.0,
                     extra_imu_topic=True)


def _json(capsys, argv) -> dict:
    assert main(argv) == 0
    return json.loads(capsys.readouterr().out)


def _error(capsys, argv) -> str:
    assert main(argv) == 2
    return capsys.readouterr().err


def test_info_of_a_bag_is_that_of_its_folder(capsys, folder, full_bag, calib_files):
    bag = _json(capsys, ["info", str(full_bag), "--imu-calib", str(calib_files[1]), "--json"])
    ref = _json(capsys, ["info", str(folder), "--json"])
    for key in ("duration_s", "imu", "cameras", "imu_camera_overlap_s", "static_intervals", "moving"):
        assert bag[key] == ref[key], key
    assert bag["dataset"] == str(full_bag) and not bag["ground_truth"]["present"]
    assert not bag["warnings"]  # the folder's only warning is about its 4 absent cam1 images
    # Without a noise model the defaults are used, and the report says so.
    bare = _json(capsys, ["info", str(full_bag), "--json"])
    assert any("no IMU noise model" in w for w in bare["warnings"])


def test_run_on_a_bag_gives_the_folders_trajectory(capsys, tmp_path, folder, full_bag, calib_files):
    camchain, imu_yaml = calib_files
    got = _json(capsys, ["run", str(full_bag), "--calib", str(camchain), "--imu-calib", str(imu_yaml),
                         "--out", str(tmp_path / "bag.txt"), "--quiet", "--json"])
    _json(capsys, ["run", str(folder), "--out", str(tmp_path / "folder.txt"), "--quiet", "--json"])
    a, b = np.loadtxt(tmp_path / "bag.txt"), np.loadtxt(tmp_path / "folder.txt")
    assert got["frames_processed"] == len(b) > 50
    np.testing.assert_array_equal(a[:, 0], b[:, 0])
    np.testing.assert_allclose(a[:, 1:], b[:, 1:], atol=1e-9)  # camchain inverts T_BS: rounding only


@pytest.mark.parametrize("kind", ["ros1", "ros2-sqlite", "ros2-mcap"])
def test_convert_writes_the_same_samples_and_pixels(capsys, tmp_path, folder, calib_files, kind):
    bag = write_bag(folder, tmp_path / ("b.bag" if kind == "ros1" else "b"), ros1=kind == "ros1",
                    mcap=kind == "ros2-mcap", max_frames=4, imu_seconds=2.0, compressed=kind == "ros2-mcap",
                    encoding="bgr8" if kind == "ros2-sqlite" else "mono8")
    out = tmp_path / "euroc"
    summary = _json(capsys, ["convert", str(bag), "--out", str(out), "--calib", str(calib_files[0]), "--json"])
    assert summary["imu_topic"] == "/imu0" and summary["cam_topics"] == ["/cam0/image_raw", "/cam1/image_raw"]
    ref, got = load_euroc(folder), load_euroc(out)
    n = len(got.imu)
    assert n == summary["imu_samples"] == int((ref.imu.t <= ref.imu.t[0] + 2.0).sum())
    np.testing.assert_array_equal(got.imu.t_ns, ref.imu.t_ns[:n])  # header stamps, not bag times
    np.testing.assert_array_equal(got.imu.gyro, ref.imu.gyro[:n])
    np.testing.assert_array_equal(got.imu.accel, ref.imu.accel[:n])
    for cam_ref, cam in zip(ref.cameras, got.cameras, strict=True):
        np.testing.assert_array_equal(cam.t_ns, cam_ref.t_ns[:4])
        assert cam.calib.intrinsics == pytest.approx(cam_ref.calib.intrinsics)
        for k in range(4):
            img, img_ref = cam.image(k), cam_ref.image(k)
            if kind == "ros2-sqlite":  # bgr8 of a gray image converts back to the same gray
                np.testing.assert_allclose(img.astype(int), img_ref.astype(int), atol=1)
            else:
                np.testing.assert_array_equal(img, img_ref)
    assert _error(capsys, ["convert", str(bag), "--out", str(out)]).count("new or empty folder")


def test_topic_selection_and_its_errors(capsys, tmp_path, folder, small_bag, calib_files):
    topics = {t.topic: (t.msgtype, t.count) for t in bag_topics(small_bag)}
    assert topics["/imu1"] == ("sensor_msgs/msg/Imu", 201) and topics["/cam0/image_raw"][1] == 3
    assert "--imu-topic" in _error(capsys, ["info", str(small_bag)])  # two IMU topics
    report = _json(capsys, ["info", str(small_bag), "--imu-topic", "/imu1", "--cam-topic", "/cam1/image_raw",
                            "--json"])
    assert report["imu"]["count"] == 201 and [c["count"] for c in report["cameras"]] == [3]
    assert "/nope" in _error(capsys, ["info", str(small_bag), "--imu-topic", "/imu0", "--cam-topic", "/nope"])
    assert "--calib" in _error(capsys, ["run", str(small_bag), "--imu-topic", "/imu0", "--out", str(tmp_path / "t")])
    assert "ROS bags only" in _error(capsys, ["info", str(folder), "--imu-topic", "/imu0"])
    one_cam = tmp_path / "one.yaml"
    write_camchain(one_cam, [load_euroc(folder).cameras[0].calib])
    assert "1 camera(s)" in _error(capsys, ["track", str(small_bag), "--imu-topic", "/imu0", "--calib",
                                            str(one_cam), "--out", str(tmp_path / "f.csv")])
    broken = tmp_path / "broken.bag"
    broken.write_bytes(b"#ROSBAG V2.0\n" + bytes(range(256)) * 4)
    assert "not a readable ROS bag" in _error(capsys, ["info", str(broken)])


def test_images_of_different_sizes_are_an_error(capsys, tmp_path, folder):
    from _bags import _typestore, image_msg, imu_msg
    from rosbags.rosbag1 import Writer

    ts = _typestore(True)
    imu = read_imu_csv(folder / "mav0" / "imu0" / "data.csv")
    with Writer(tmp_path / "sizes.bag") as w:
        ci = w.add_connection("/imu0", "sensor_msgs/msg/Imu", typestore=ts)
        cc = w.add_connection("/cam0/image_raw", "sensor_msgs/msg/Image", typestore=ts)
        for k in range(20):
            t = int(imu.t_ns[k])
            w.write(ci, t, ts.serialize_ros1(imu_msg(ts, t, imu.gyro[k], imu.accel[k]), "sensor_msgs/msg/Imu"))
            if k % 10 == 0:
                img = np.zeros((48, 64 + k, ), np.uint8)
                w.write(cc, t, ts.serialize_ros1(image_msg(ts, t, img), "sensor_msgs/msg/Image"))
    assert "different sizes" in _error(capsys, ["info", str(tmp_path / "sizes.bag")])


def test_decode_image_encodings():
    from rosbags.typesys import Stores, get_typestore

    Image = get_typestore(Stores.ROS2_HUMBLE).types["sensor_msgs/msg/Image"]
    rng = np.random.default_rng(0)
    gray = rng.integers(0, 256, (5, 7), dtype=np.uint8)
    rgb = np.dstack([gray, 255 - gray, gray // 2])

    def msg(arr, enc, big=0, pad=0):
        rows = arr.reshape(arr.shape[0], -1).view(np.uint8)
        rows = np.hstack([rows, np.zeros((rows.shape[0], pad), np.uint8)])
        return Image(header=None, height=arr.shape[0], width=arr.shape[1], encoding=enc, is_bigendian=big,
                     step=rows.shape[1], data=rows.ravel())

    np.testing.assert_array_equal(decode_image(msg(gray, "mono8", pad=3), "/c"), gray)
    np.testing.assert_array_equal(decode_image(msg(rgb, "rgb8"), "/c"), cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY))
    wide = gray.astype("<u2") * 256 + 17
    np.testing.assert_array_equal(decode_image(msg(wide, "mono16"), "/c"), gray)
    np.testing.assert_array_equal(decode_image(msg(wide.astype(">u2"), "mono16", big=1), "/c"), gray)
    with pytest.raises(VinkitError, match="bayer_rggb8"):
        decode_image(msg(gray, "bayer_rggb8"), "/c")
    short = msg(gray, "mono8")
    short.data = short.data[:-1]
    with pytest.raises(VinkitError, match="bytes"):
        decode_image(short, "/c")
