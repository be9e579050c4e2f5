"""Output paths are checked before any work, missing folders are created, and a closed pipe
(``vinkit ... | head``) ends the command quietly."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from vinkit.cli.main import main


def test_missing_output_folders_are_created(euroc_start: Path, tmp_path: Path):
    out = tmp_path / "a" / "b" / "gt.txt"
    assert main(["convert", str(euroc_start), "--out", str(out)]) == 0
    assert out.is_file() and out.stat().st_size > 0


@pytest.mark.parametrize("argv_tail", [["convert", "{start}", "--out", "{tmp}"],
                                       ["simulate", "--duration", "1", "--out", "{file}"],
                                       ["convert", "{start}", "--out", "{file}/x.txt"]])
def test_file_and_folder_mixed_up_are_named(euroc_start: Path, tmp_path: Path, capsys, argv_tail):
    afile = tmp_path / "afile"
    afile.write_text("x")
    argv = [a.format(start=euroc_start, tmp=tmp_path, file=afile) for a in argv_tail]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "--out" in err and ("a folder is expected" in err or "a file is expected" in err
                               or "is a file, not a folder" in err)
    assert afile.read_text() == "x"  # nothing was overwritten


@pytest.mark.skipif(not Path("/proc/self").is_dir(), reason="needs Linux /proc (unwritable even for root)")
@pytest.mark.parametrize("argv", [["convert", "{start}", "--out", "/proc/vinkit_gt.txt"],
                                  ["simulate", "--duration", "1", "--out", "/proc/vinkit_sim"],
                                  ["run", "{start}", "--out", "/proc/vinkit_t.txt"],
                                  ["run", "{start}", "--out", "{tmp}/t.txt", "--covariance", "/proc/vinkit_c.txt"]])
def test_unwritable_outputs_are_refused_before_the_work(euroc_start: Path, tmp_path: Path, capsys, argv):
    assert main([a.format(start=euroc_start, tmp=tmp_path) for a in argv]) == 2
    assert "cannot write in /proc" in capsys.readouterr().err


def test_closed_pipe_is_not_a_traceback(euroc_start: Path):
    """The reader of stdout is gone before the first write (as ``| head`` after its lines): every
    write raises EPIPE, and the command must still end with status 0 and no traceback."""
    import os

    imu = euroc_start / "mav0" / "imu0" / "data.csv"
    cmd = [sys.executable, "-m", "vinkit.cli.main", "preintegrate", str(imu), "--t0", "1403715274",
           "--t1", "1403715275", "--model", "cpi1"]
    read_end, write_end = os.pipe()
    os.close(read_end)
    try:
        proc = subprocess.run(cmd, stdout=write_end, stderr=subprocess.PIPE, timeout=300, check=False)
    finally:
        os.close(write_end)
    err = proc.stderr.decode()
    assert "Traceback" not in err and "BrokenPipe" not in err, err
    assert proc.returncode == 0
