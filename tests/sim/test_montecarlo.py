"""Monte Carlo engine: grids, failures recorded, summaries, same numbers on local and Dask executors."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from vinkit.errors import VinkitError
from vinkit.sim.montecarlo import expand_params, run_trials, simulation_trial

PARAMS = [
    {"trajectory": "circle", "duration": 1.0, "n_features": 20, "stereo": False},
    {"trajectory": "random-fnt", "duration": 1.0, "n_features": 20, "noise": "xsens"},
    {"trajectory": "no-such-trajectory", "duration": 1.0},
]


def _numbers(result):
    return result.table.drop(columns=["wall_s", "error"])


def test_grid_expansion():
    sets = expand_params({"a": [1, 2], "b": ["x", "y", "z"], "c": 5})
    assert len(sets) == 6 and sets[0] == {"a": 1, "b": "x", "c": 5} and sets[-1]["b"] == "z"
    assert expand_params([{"a": 1}]) == [{"a": 1}]
    with pytest.raises(VinkitError, match="params"):
        expand_params([])


@pytest.fixture(scope="module")
def local_result():
    return run_trials(simulation_trial, PARAMS, seeds=[3, 4], workers=2, progress=False)


def test_local_pool_records_results_and_failures(local_result):
    table = local_result.table
    assert list(table["trial"]) == list(range(6)) and list(table["seed"]) == [3, 4] * 3
    failed = table[table["error"].notna()]
    assert list(failed["trajectory"]) == ["no-such-trajectory"] * 2
    assert failed["error"].str.contains("VinkitError").all()
    assert failed["error"].str.contains("no-such-trajectory").all()
    ok = table[table["error"].isna()]
    assert np.all(ok["features_per_frame"] == 20)
    # The xsens preset has 1 deg/s per sample at 100 Hz (FnT 3.3.2): at 200 Hz, sqrt(2) deg/s.
    xs = ok[ok["noise"] == "xsens"]
    np.testing.assert_allclose(xs["gyro_noise_std"], np.deg2rad(1.0) * np.sqrt(2), rtol=0.1)
    # Same seed and parameters in this process (workers=1) gives the same numbers.
    again = run_trials(simulation_trial, PARAMS, seeds=[3, 4], workers=1, progress=False)
    pd.testing.assert_frame_equal(_numbers(again), _numbers(local_result))


def test_summary_and_json(local_result):
    summary = local_result.summary()
    row = summary[(summary["trajectory"] == "circle") & (summary["metric"] == "features_per_frame")]
    assert row["mean"].item() == 20 and row["count"].item() == 2
    failed = summary[summary["trajectory"] == "no-such-trajectory"]
    assert (failed["failed"] == 2).all() and (failed["count"] == 0).all()
    obs = local_result.table.loc[local_result.table["trajectory"] == "random-fnt", "observations"]
    row = summary[(summary["trajectory"] == "random-fnt") & (summary["metric"] == "observations")]
    assert row["median"].item() == pytest.approx(np.median(obs))
    doc = json.loads(local_result.to_json())
    assert doc["n_trials"] == 6 and doc["n_failed"] == 2 and len(doc["trials"]) == 6


def test_dask_local_cluster_gives_the_same_numbers(local_result):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        dask_result = run_trials(simulation_trial, PARAMS, seeds=[3, 4],
                                 scheduler=cluster.scheduler_address, progress=False)
    pd.testing.assert_frame_equal(_numbers(dask_result), _numbers(local_result))
    assert dask_result.table["error"].notna().sum() == 2


def test_invalid_arguments():
    with pytest.raises(VinkitError, match="seeds"):
        run_trials(simulation_trial, None, seeds=0)
    with pytest.raises(VinkitError, match="workers"):
        run_trials(simulation_trial, None, seeds=1, workers=0)
