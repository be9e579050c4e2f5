"""Layering: the library packages never import the simulator, the studies or the CLI.

Checked on the source (``ast``), not by importing, so imports inside functions and relative
imports count too (docs/DEVELOPING.md, "Layout and layers").
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

import vinkit

ROOT = Path(vinkit.__file__).resolve().parent.parent  # the folder that holds vinkit/
LIBRARY = ("init", "estimation", "imu", "geometry", "vision", "observability", "datasets")
FORBIDDEN = ("vinkit.sim", "vinkit.studies", "vinkit.cli")


def imported_modules(path: Path, root: Path = ROOT) -> list[tuple[int, str]]:
    """``(line, absolute module name)`` of every import in ``path`` (a module under ``root``), at
    any depth; ``from X import y`` counts as both ``X`` and ``X.y`` (``y`` may be a submodule)."""
    parts = path.relative_to(root).with_suffix("").parts
    package = list(parts[:-1])  # the package a relative import starts from (also for __init__)
    out = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            out += [(node.lineno, alias.name) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[: len(package) - (node.level - 1)]
                name = ".".join(base + ([node.module] if node.module else []))
            else:
                name = node.module
            out.append((node.lineno, name))
            out += [(node.lineno, f"{name}.{alias.name}") for alias in node.names]
    return out


def _forbidden(name: str) -> bool:
    return any(name == f or name.startswith(f + ".") for f in FORBIDDEN)


@pytest.mark.parametrize("package", LIBRARY)
def test_library_packages_do_not_import_sim_studies_or_cli(package):
    files = sorted((ROOT / "vinkit" / package).rglob("*.py"))
    assert files, f"no modules under {ROOT / 'vinkit' / package}"
    bad = [f"{path.relative_to(ROOT)}:{line}: {name}"
           for path in files for line, name in imported_modules(path) if _forbidden(name)]
    assert not bad, "library modules import a higher layer:\n" + "\n".join(bad)


def test_the_check_sees_relative_and_nested_imports(tmp_path):
    probe = tmp_path / "vinkit" / "init" / "probe.py"
    probe.parent.mkdir(parents=True)
    probe.write_text("from ..sim import simulate_imu\nfrom .. import studies\nfrom .bounds import cramer_rao\n"
                     "def f():\n    import vinkit.cli.main\n    from vinkit import sim\n")
    names = [name for _, name in imported_modules(probe, tmp_path)]
    assert {"vinkit.sim", "vinkit.studies", "vinkit.cli.main", "vinkit.init.bounds"} <= set(names)
    assert [n for n in names if _forbidden(n)] == [
        "vinkit.sim", "vinkit.sim.simulate_imu", "vinkit.studies", "vinkit.cli.main", "vinkit.sim"]
