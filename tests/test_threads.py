"""Thread control (vinkit.threads) and the CLI's --threads option."""

from __future__ import annotations

import numba
import pytest
from threadpoolctl import threadpool_info

from vinkit.cli.main import main
from vinkit.errors import VinkitError
from vinkit.threads import ENV_VAR, configured_threads, limit_threads


def test_default_is_one_thread_and_the_limit_applies(monkeypatch):
    monkeypatch.delenv(ENV_VAR, raising=False)
    assert configured_threads() == 1
    assert limit_threads() == 1
    assert all(p["num_threads"] == 1 for p in threadpool_info())  # BLAS/OpenMP pools
    assert numba.get_num_threads() == 1


def test_environment_and_argument(monkeypatch):
    monkeypatch.setenv(ENV_VAR, "2")
    assert configured_threads() == 2
    assert configured_threads(3) == 3  # the argument wins
    for bad in ("0", "two", "-1"):
        monkeypatch.setenv(ENV_VAR, bad)
        with pytest.raises(VinkitError, match=ENV_VAR):
            configured_threads()
    with pytest.raises(VinkitError, match="--threads"):
        configured_threads(0)
    monkeypatch.delenv(ENV_VAR)
    limit_threads(1)


def test_cli_rejects_a_bad_thread_count_before_any_work(capsys, monkeypatch):
    monkeypatch.delenv(ENV_VAR, raising=False)
    assert main(["--threads", "0", "info", "/nonexistent"]) == 2
    assert "--threads must be a whole number >= 1" in capsys.readouterr().err
    assert main(["info", "/nonexistent", "--threads", "-2"]) == 2  # also after the command
    assert "--threads" in capsys.readouterr().err
    limit_threads(1)
