"""Property-based fuzzing of every reader (issue 17): random corruptions of real files give a
clean :class:`VinkitError` or a parse, never another exception.

Each reader gets ``FUZZ_EXAMPLES`` examples (500 in CI; ``VINKIT_FUZZ_EXAMPLES=20000`` for a
nightly-style run). A corruption is 1-3 edits of the file's text: a slice replaced by hostile
tokens (NaN, inf, huge exponents, signs, separators, non-ASCII, NUL), a slice deleted, a line
duplicated or swapped with the next, or the file truncated; a few examples write raw bytes.
"""

from __future__ import annotations

import contextlib
import os
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from vinkit.datasets import read_features_csv, read_imu_csv, read_tum
from vinkit.datasets.euroc import (
    read_camera_csv,
    read_camera_yaml,
    read_groundtruth_csv,
    read_imu_yaml,
)
from vinkit.datasets.tracks_csv import load_tracks_csv
from vinkit.errors import VinkitError
from vinkit.observability.system import load_system
from vinkit.render.scene import load_scene
from vinkit.sim.dataset import SimConfig

FUZZ_EXAMPLES = int(os.environ.get("VINKIT_FUZZ_EXAMPLES", "500"))
TOKENS = ["nan", "inf", "-inf", "1e400", "-1e-400", "-", "+", ",", ";", " ", "\t", "\n", "\r\n", "#", ":",
          "[", "]", "{", "}", "'", '"', "0", "00", "-0", "9" * 25, "1.5", ".", "e", "x", "é", "\x00", "true",
          "null", "~", "- ", ": ", "!!python/object:os.system", "&a", "*a", "---", "0x1F", "1_000"]


def _head(path: Path, lines: int) -> str:
    with path.open(encoding="utf-8") as fh:
        return "".join(line for _, line in zip(range(lines), fh, strict=False))


@st.composite
def corrupted(draw, text: str) -> str | bytes:
    if draw(st.integers(0, 19)) == 0:
        return draw(st.binary(min_size=0, max_size=200))
    for _ in range(draw(st.integers(1, 3))):
        n = len(text)
        a = draw(st.integers(0, n))
        b = draw(st.integers(a, min(n, a + 40)))
        op = draw(st.sampled_from(["replace", "delete", "dup", "swap", "truncate"]))
        if op == "replace":
            text = text[:a] + "".join(draw(st.lists(st.sampled_from(TOKENS), min_size=1, max_size=4))) + text[b:]
        elif op == "delete":
            text = text[:a] + text[b:]
        elif op == "truncate":
            text = text[:a]
        else:
            lines = text.splitlines(keepends=True)
            if len(lines) >= 2:
                i = draw(st.integers(0, len(lines) - 2))
                lines[i + 1:i + 1] = [lines[i]] if op == "dup" else []
                if op == "swap":
                    lines[i], lines[i + 1] = lines[i + 1], lines[i]
                text = "".join(lines)
    return text


def _write(path: Path, content: str | bytes) -> None:
    if isinstance(content, bytes):
        path.write_bytes(content)
    else:
        path.write_text(content, encoding="utf-8", errors="surrogateescape")


def _fuzz(seed_text: str, path: Path, read) -> None:
    """Run ``read(path)`` on ``FUZZ_EXAMPLES`` corruptions of ``seed_text``."""
    read_clean_or_refuse(path, seed_text, read)  # the uncorrupted file parses

    @settings(max_examples=FUZZ_EXAMPLES, deadline=None, derandomize=True,
              suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
    @given(corrupted(seed_text))
    def run(content):
        _write(path, content)
        with contextlib.suppress(VinkitError):  # a clean refusal is fine; anything else fails
            read(path)

    run()


def read_clean_or_refuse(path: Path, text: str, read) -> None:
    _write(path, text)
    read(path)


@pytest.fixture(scope="module")
def work(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("fuzz")


def test_imu_csv(euroc_start, work):
    _fuzz(_head(euroc_start / "mav0" / "imu0" / "data.csv", 30), work / "imu.csv", read_imu_csv)


def test_groundtruth_csv(euroc_start, work):
    src = _head(euroc_start / "mav0" / "state_groundtruth_estimate0" / "data.csv", 30)
    _fuzz(src, work / "gt.csv", lambda p: read_groundtruth_csv(p, 1403715273262142976))


def test_camera_data_csv(euroc_start, work):
    folder = work / "cam0"
    folder.mkdir(exist_ok=True)
    _fuzz(_head(euroc_start / "mav0" / "cam0" / "data.csv", 30), folder / "data.csv",
          lambda p: read_camera_csv(p.parent, warnings=[]))


def test_camera_sensor_yaml(euroc_start, work):
    _fuzz((euroc_start / "mav0" / "cam0" / "sensor.yaml").read_text(), work / "cam.yaml", read_camera_yaml)


def test_imu_sensor_yaml(euroc_start, work):
    _fuzz((euroc_start / "mav0" / "imu0" / "sensor.yaml").read_text(), work / "imu.yaml", read_imu_yaml)


def test_tum(shared_dir, work):
    _fuzz(_head(shared_dir / "data" / "euroc_v101_tracks30s" / "groundtruth_imu.txt", 30), work / "traj.txt",
          read_tum)


def test_tracks_csv(shared_dir, work):
    src = shared_dir / "data" / "euroc_v101_tracks30s" / "eqvio_processed_30s.csv"
    lines = src.read_text().splitlines(keepends=True)
    meta = [ln for ln in lines if ln.startswith("meta")]
    rows = [ln for ln in lines[1:] if not ln.startswith("meta")]
    _fuzz("".join([lines[0], *meta, *rows[:25]]), work / "tracks.csv", load_tracks_csv)


def test_features_csv(work):
    from vinkit.datasets import write_features_csv
    from vinkit.sim.dataset import simulate_dataset

    data = simulate_dataset(SimConfig(duration=0.3, n_features=8, stereo=True))
    write_features_csv(work / "f0.csv", data.tracks)
    _fuzz(_head(work / "f0.csv", 40), work / "features.csv", read_features_csv)


def test_observability_yaml(work):
    import vinkit.observability

    catalog = Path(vinkit.observability.__file__).parent / "catalog" / "fnt-thm1.yaml"
    _fuzz(catalog.read_text(), work / "system.yaml", load_system)


def test_sim_yaml(work):
    from vinkit.sim.dataset import simulate_dataset

    simulate_dataset(SimConfig(duration=0.3, n_features=5), work / "sim")
    _fuzz((work / "sim" / "sim.yaml").read_text(), work / "sim.yaml", SimConfig.from_yaml)


def test_scene_yaml(work):
    text = ("room: {min: [-3, -3, 0], max: [3, 3, 3]}\nboxes:\n  - {min: [1, 1, 0], max: [2, 2, 1]}\n"
            "planes:\n  - {origin: [0, 0, 1], u: [1, 0, 0], v: [0, 1, 0], size: [1, 1]}\ntexel_size: 0.005\n")
    p_W = np.zeros((1, 3))
    _fuzz(text, work / "scene.yaml", lambda p: load_scene(p, p_W))


@st.composite
def corrupted_bytes(draw, data: bytes) -> bytes:
    """1-4 byte-level edits of a binary file: bytes overwritten, a slice deleted, truncation."""
    for _ in range(draw(st.integers(1, 4))):
        n = len(data)
        a = draw(st.integers(0, n))
        op = draw(st.sampled_from(["overwrite", "delete", "truncate"]))
        if op == "overwrite":
            data = data[:a] + draw(st.binary(min_size=1, max_size=8)) + data[a + 8:]
        elif op == "delete":
            data = data[:a] + data[min(n, a + draw(st.integers(1, 64))):]
        else:
            data = data[:a]
    return data


@pytest.mark.parametrize("ros1", [True, False], ids=["ros1", "ros2"])
def test_ros_bag(euroc_start, work, ros1):
    """A small bag (20 IMU messages, 2 tiny images) with its bytes corrupted."""
    pytest.importorskip("rosbags")
    import shutil

    from _bags import _typestore, image_msg, imu_msg

    from vinkit.datasets.rosbag import load_bag

    ts = _typestore(ros1)
    imu = read_imu_csv(euroc_start / "mav0" / "imu0" / "data.csv")
    src = work / ("seed.bag" if ros1 else "seed2")
    shutil.rmtree(src, ignore_errors=True)
    if ros1:
        from rosbags.rosbag1 import Writer
        writer, kw, ser = Writer(src), {}, ts.serialize_ros1
    else:
        from rosbags.rosbag2 import Writer
        writer, kw, ser = Writer(src, version=8), {"serialization_format": "cdr"}, ts.serialize_cdr
    with writer as w:
        ci = w.add_connection("/imu0", "sensor_msgs/msg/Imu", typestore=ts, **kw)
        cc = w.add_connection("/cam0/image_raw", "sensor_msgs/msg/Image", typestore=ts, **kw)
        for k in range(20):
            t = int(imu.t_ns[k])
            w.write(ci, t, ser(imu_msg(ts, t, imu.gyro[k], imu.accel[k]), "sensor_msgs/msg/Imu"))
            if k % 10 == 0:
                img = np.arange(12 * 16, dtype=np.uint8).reshape(12, 16)
                w.write(cc, t, ser(image_msg(ts, t, img), "sensor_msgs/msg/Image"))
    seed_file = src if ros1 else next(src.glob("*.db3"))
    seed = seed_file.read_bytes()
    load_bag(src, require_calibration=False)  # the uncorrupted bag reads

    @settings(max_examples=FUZZ_EXAMPLES, deadline=None, derandomize=True,
              suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
    @given(corrupted_bytes(seed))
    def run(content):
        seed_file.write_bytes(content)
        with contextlib.suppress(VinkitError):
            load_bag(src, require_calibration=False)

    run()
