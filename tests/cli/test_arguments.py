"""Arguments as users type them: negative vectors after their option."""

from __future__ import annotations

import json

from vinkit.cli.main import main


def test_negative_vector_values_are_taken_for_their_option(euroc_start, capsys):
    imu = str(euroc_start / "mav0" / "imu0" / "data.csv")
    base = ["preintegrate", imu, "--t0", "1403715278.262", "--t1", "1403715278.562", "--json"]
    assert main([*base, "--bg", "-0.002,0.01,0.03", "--ba", "-0.1,0,0"]) == 0
    spaced = json.loads(capsys.readouterr().out)
    assert main([*base, "--bg=-0.002,0.01,0.03", "--ba=-0.1,0,0"]) == 0
    assert json.loads(capsys.readouterr().out) == spaced
    assert main([*base, "--bg", "0,0,0"]) == 0
    assert json.loads(capsys.readouterr().out)["alpha"] != spaced["alpha"]
