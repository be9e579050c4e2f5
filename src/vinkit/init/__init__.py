"""Closed-form visual-inertial structure from motion (Martinelli ICRA 2011, FnT 2013 Ch. 3-4).

* :class:`ClosedFormSolver` / :class:`ClosedFormResult`: the solver with ``|G| = g`` enforced
  exactly, optional accelerometer-bias unknowns and gyro-bias refinement.
* :func:`classify` / :class:`Solvability`: unique / two / infinite (FnT Thm. 6, Table 3.1).
* :func:`histogram_vote`: outlier detection by single-feature solutions (FnT Sec. 4.1).
"""

from vinkit.init.closed_form import (
    ClosedFormResult,
    ClosedFormSolver,
    Solution,
    gravity_constrained_lstsq,
    imu_terms,
    roll_pitch_from_gravity,
    roll_pitch_from_rotation,
)
from vinkit.init.solvability import InfiniteSolutionsError, Solvability, classify, default_rank_tol
from vinkit.init.system import ImuTerms, build_system, unit_bearings

__all__ = [
    "ClosedFormResult",
    "ClosedFormSolver",
    "ImuTerms",
    "InfiniteSolutionsError",
    "Solution",
    "Solvability",
    "build_system",
    "classify",
    "default_rank_tol",
    "gravity_constrained_lstsq",
    "imu_terms",
    "roll_pitch_from_gravity",
    "roll_pitch_from_rotation",
    "unit_bearings",
]
