"""The systems of the papers, runnable by name (YAML files in ``vinkit/observability/catalog/``).

======================== ===================================================================
name                     system
======================== ===================================================================
unicycle-gps             FnT Sec. 2.3.1, eq. 2.8-2.9
unicycle-gps-unknown-v   FnT Sec. 2.5.2, eq. 2.17 (linear speed unknown)
icra2011                 ICRA 2011 eq. 1-3 (camera + IMU, one feature): symmetry eq. 4
fnt-thm1 ... fnt-thm5    FnT Theorems 1-5 (biases, g, extrinsics; 1-2 accelerometers, no gyro)
range-2d                 not from the papers: unicycle with a range to a beacon at the origin
bearing-2d               not from the papers: unicycle with the bearing (atan2) of a landmark
vi-extrinsics            camera + IMU, one landmark, unknown camera-IMU p_BC and rotation:
                         general motion leaves global position and yaw (issue 16)
vi-extrinsics-rotation   the same rotating about the IMU origin: |p_BC| joins the symmetries
======================== ===================================================================
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from vinkit.errors import VinkitError
from vinkit.observability.system import ControlSystem, load_system

_DIR = "catalog"


def _files() -> dict[str, Path]:
    root = resources.files("vinkit.observability") / _DIR
    return {Path(str(f)).stem: Path(str(f)) for f in root.iterdir() if str(f).endswith(".yaml")}


def catalog_names() -> list[str]:
    """Names of the catalog systems, sorted."""
    return sorted(_files())


def catalog_path(name: str) -> Path:
    """Path of the YAML file of catalog entry ``name``."""
    files = _files()
    if name not in files:
        raise VinkitError(f"unknown catalog system {name!r}; available: {', '.join(sorted(files))}")
    return files[name]


def load_catalog(name: str) -> ControlSystem:
    """The catalog system ``name`` (see :func:`catalog_names`)."""
    return load_system(catalog_path(name))
