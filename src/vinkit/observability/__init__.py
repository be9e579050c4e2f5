"""Nonlinear observability analysis (Martinelli, FnT 2013 Ch. 2; ICRA 2011 Sec. III).

Describe a control-affine system (:func:`from_sympy`, :func:`load_system` for YAML), then
:func:`analyze` it: rank criterion, continuous symmetries as vector fields, observable-mode checks,
and the extended criterion for unknown inputs.  Ranks are exact at random points of GF(p) with a
stated failure probability (:mod:`vinkit.observability.rank`).  The papers' systems are in the
catalog (:func:`load_catalog`, :func:`catalog_names`).

Depends only on sympy, numpy and :mod:`vinkit.errors`.
"""

from vinkit.observability.catalog import catalog_names, catalog_path, load_catalog
from vinkit.observability.lie import LieEvaluator, lie_derivative
from vinkit.observability.symmetry import ObservabilityResult, analyze
from vinkit.observability.system import ControlSystem, from_dict, from_sympy, load_system

__all__ = [
    "ControlSystem",
    "LieEvaluator",
    "ObservabilityResult",
    "analyze",
    "catalog_names",
    "catalog_path",
    "from_dict",
    "from_sympy",
    "lie_derivative",
    "load_catalog",
    "load_system",
]
