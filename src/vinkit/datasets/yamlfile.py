"""YAML files of vinkit's own formats (scenes, ``sim.yaml``/``render.yaml``, Kalibr files)."""

from __future__ import annotations

from pathlib import Path

import yaml

from vinkit.errors import VinkitError


def load_yaml_mapping(path: str | Path, what: str) -> dict:
    """The top-level mapping of the YAML file ``path``; :class:`VinkitError` naming the file when
    it is absent (``"<what> not found"``), not YAML, or not a mapping. Undecodable bytes are
    replaced, so a corrupt file is a parse error, never a ``UnicodeDecodeError``."""
    path = Path(path)
    if not path.is_file():
        raise VinkitError(f"{what} not found", source=path)
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8", errors="replace"))
    except yaml.YAMLError as exc:
        raise VinkitError(f"not valid YAML ({exc})", source=path) from None
    if not isinstance(data, dict):
        raise VinkitError(f"expected a YAML mapping, got {type(data).__name__}", source=path)
    return data
