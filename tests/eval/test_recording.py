"""Rerun recordings: what is written is what the trajectory and landmarks were (read back)."""

import numpy as np
import pytest

from vinkit.errors import VinkitError
from vinkit.geometry import Exp

rr = pytest.importorskip("rerun", reason="rerun-sdk (the viz extra) is not installed")
RrdReader = pytest.importorskip("rerun.chunk").RrdReader

from vinkit.eval.recording import write_rerun  # noqa: E402


def _columns(path):
    out = {}
    for chunk in RrdReader(path).stream():
        rb = chunk.to_record_batch()
        for name in rb.schema.names:
            out.setdefault((chunk.entity_path, name), []).extend(rb.column(name).to_pylist())
    return out


def test_poses_and_landmarks_round_trip(tmp_path):
    n = 6
    t = 100.0 + 0.1 * np.arange(n)
    R = np.stack([Exp([0.0, 0.0, 0.3 * k]) for k in range(n)])
    p = np.column_stack([np.arange(n), np.zeros(n), 0.5 * np.ones(n)])
    lms = [np.random.default_rng(k).normal(size=(k + 1, 3)) for k in range(n)]
    path = write_rerun(tmp_path / "run.rrd", t, R, p, lms, ground_truth=p + 0.01)
    cols = _columns(path)
    np.testing.assert_allclose(np.array(cols[("/world/body", "Transform3D:translation")]).reshape(n, 3), p)
    q = np.array(cols[("/world/body", "Transform3D:quaternion")]).reshape(n, 4)  # x y z w
    np.testing.assert_allclose(q[:, 2], np.sin(0.15 * np.arange(n)), atol=1e-6)
    np.testing.assert_allclose(q[:, 3], np.cos(0.15 * np.arange(n)), atol=1e-6)
    times = np.array(cols[("/world/body", "time")], dtype="timedelta64[ns]").astype(np.int64) * 1e-9
    np.testing.assert_allclose(times, t - t[0], atol=1e-9)
    pts = cols[("/world/landmarks", "Points3D:positions")]
    assert [len(x) for x in pts] == [k + 1 for k in range(n)]
    np.testing.assert_allclose(np.array(pts[-1]), lms[-1], rtol=1e-6)  # float32 storage
    assert ("/world/ground_truth", "LineStrips3D:strips") in cols


def test_mismatched_landmarks_are_refused(tmp_path):
    with pytest.raises(VinkitError, match="one entry per pose"):
        write_rerun(tmp_path / "x.rrd", np.arange(3.0), np.stack([np.eye(3)] * 3), np.zeros((3, 3)), [np.zeros((1, 3))])


def test_keyframes_and_graph_edges_round_trip(tmp_path):
    n = 5
    p = np.column_stack([np.arange(n, dtype=float), np.zeros(n), np.zeros(n)])
    R = np.stack([np.eye(3)] * n)
    chain = np.stack([p[[0, 2]], p[[2, 4]]])  # (2, 2, 3)
    loop = p[[0, 4]][None]  # (1, 2, 3)
    path = write_rerun(tmp_path / "g.rrd", np.arange(n, dtype=float), R, p, keyframes=p[[0, 2, 4]],
                       edges={"keyframes": chain, "loop_closures": loop})
    cols = _columns(path)
    np.testing.assert_allclose(np.array(cols[("/world/keyframes", "Points3D:positions")][0]), p[[0, 2, 4]])
    strips = cols[("/world/graph/keyframes", "LineStrips3D:strips")][0]
    np.testing.assert_allclose(np.array(strips), chain)
    np.testing.assert_allclose(np.array(cols[("/world/graph/loop_closures", "LineStrips3D:strips")][0]), loop)
    assert ("/world/landmarks", "Points3D:positions") not in cols
