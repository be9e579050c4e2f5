"""Where the project's shared material (papers, real data) lives: ``$VINKIT_SHARED`` or ``../shared``."""

from __future__ import annotations

import os
from pathlib import Path


def shared_dir() -> Path | None:
    """The shared folder: ``$VINKIT_SHARED`` if set, else ``../shared`` beside the repository root.

    Returns None when neither exists (callers decide whether that is an error or a skip).
    """
    env = os.environ.get("VINKIT_SHARED")
    candidates = [Path(env)] if env else []
    repo_root = Path(__file__).resolve().parents[3]
    candidates += [repo_root.parent / "shared", Path.cwd().parent / "shared", Path.cwd() / "shared"]
    for path in candidates:
        if (path / "data").is_dir():
            return path
    return None
