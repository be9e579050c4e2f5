"""The package surface: version, lazily loaded entry points, ``vinkit --version``."""

from __future__ import annotations

from importlib.metadata import version

import pytest

import vinkit
from vinkit.cli.main import main


def test_version_and_entry_points(capsys):
    assert vinkit.__version__ == version("vinkit")
    for name in vinkit.__all__:
        assert getattr(vinkit, name) is not None
    with pytest.raises(AttributeError):
        vinkit.no_such_thing  # noqa: B018
    with pytest.raises(SystemExit):
        main(["--version"])
    assert capsys.readouterr().out.strip() == f"vinkit {vinkit.__version__}"
