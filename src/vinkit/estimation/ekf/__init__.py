"""EKFs of Martinelli's papers: full state vs observable modes (ICRA 2011 Sec. V-VI.C) and the
closed-form initialization study (FnT 2013 Sec. 3.4).

* :class:`FullStateEkf` on ``[r, v, q (, p_x, p_z, A_bias, W_bias, f_3..f_N)]`` (error state on the
  quaternion, right perturbation), state type :class:`FullState`;
* :class:`ObservableModeEkf` on ``S = [F, V, m_1, m_2]`` with explicit chart handling of the
  singularities of ``m_1, m_2`` (:mod:`vinkit.estimation.ekf.modes`);
* both expose ``propagate(dt, gyro, accel)`` (one held IMU reading), ``update(ids, obs, sigma_rad)``
  (normalized pinhole coordinates (K, 2) or unit bearings (K, 3)), ``observable_modes()``,
  ``nees(truth)``, ``P`` and ``rejected`` (skipped-input counters);
* :mod:`~vinkit.estimation.ekf.initialize`: starts from ``vinkit.init``'s closed form or from a prior.

The papers' experiments behind ``vinkit ekf`` (scenarios, studies, figures) are in
:mod:`vinkit.studies` (``ekf_scenarios``, ``ekf_studies``, ``ekf_plots``).
"""

from vinkit.estimation.ekf._common import CovarianceError, EkfInputWarning
from vinkit.estimation.ekf.full import FullState, FullStateEkf
from vinkit.estimation.ekf.modes import (
    Chart,
    ObservableModes,
    gravity_direction,
    modes_from_quaternion,
    modes_rate,
    quaternion_from_modes,
    roll_pitch,
    roll_pitch_from_modes,
)
from vinkit.estimation.ekf.observable import ObservableModeEkf

__all__ = [
    "Chart",
    "CovarianceError",
    "EkfInputWarning",
    "FullState",
    "FullStateEkf",
    "ObservableModeEkf",
    "ObservableModes",
    "gravity_direction",
    "modes_from_quaternion",
    "modes_rate",
    "quaternion_from_modes",
    "roll_pitch",
    "roll_pitch_from_modes",
]
