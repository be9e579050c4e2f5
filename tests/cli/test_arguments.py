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


def test_one_time_convention_relative_or_absolute(euroc_start, capsys):
    """A time below the recording's first timestamp counts from it; one at least that is absolute;
    both are echoed."""
    from decimal import Decimal

    imu = str(euroc_start / "mav0" / "imu0" / "data.csv")
    first_ns = int((euroc_start / "mav0" / "imu0" / "data.csv").read_text().splitlines()[1].split(",")[0])
    first = Decimal(first_ns) / Decimal(10**9)
    assert main(["preintegrate", imu, "--t0", "5", "--t1", "5.3", "--json"]) == 0
    rel = json.loads(capsys.readouterr().out)
    assert main(["preintegrate", imu, "--t0", str(first + 5), "--t1", str(first + Decimal("5.3")), "--json"]) == 0
    absolute = json.loads(capsys.readouterr().out)
    assert rel["R"] == absolute["R"] and rel["alpha"] == absolute["alpha"]
    assert rel["t0_s"] == 5.0 and Decimal(rel["t0"]) == first + 5
    assert main(["preintegrate", imu, "--t0", "-1", "--t1", "0.3"]) == 2
    assert "before the recording's start" in capsys.readouterr().err


def test_track_start_relative_or_absolute(euroc_start, capsys):
    from decimal import Decimal

    cam = euroc_start / "mav0" / "cam0" / "data.csv"
    first = Decimal(int(cam.read_text().splitlines()[1].split(",")[0])) / Decimal(10**9)
    runs = []
    for start in ("4.0", str(first + 4)):
        assert main(["track", str(euroc_start), "--start", start, "--json", "--quiet"]) == 0
        runs.append(json.loads(capsys.readouterr().out))
    assert runs[0]["start_s"] == runs[1]["start_s"] == 4.0
    assert [f["timestamp_ns"] for f in runs[0]["frames"]] == [f["timestamp_ns"] for f in runs[1]["frames"]]
