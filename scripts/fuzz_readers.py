"""Nightly-style fuzzing of every reader (issue 17): ``tests/datasets/test_reader_fuzz.py`` with many
more examples per reader than CI's 500 (EuRoC CSVs and sensor.yaml, TUM, features.csv, the tracks
CSV, observability YAML, sim.yaml, scene YAML, ROS1/ROS2 bags).

    .venv/bin/python scripts/fuzz_readers.py [--examples 20000]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
from pathlib import Path


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--examples", type=int, default=20000, help="examples per reader (default 20000)")
    args = ap.parse_args()
    root = Path(__file__).resolve().parents[1]
    env = dict(os.environ, VINKIT_FUZZ_EXAMPLES=str(args.examples))
    return subprocess.call([sys.executable, "-m", "pytest", "-q", "-n", "2", "tests/datasets/test_reader_fuzz.py"],
                           cwd=root, env=env)


if __name__ == "__main__":
    sys.exit(main())
