"""The papers' simulation studies: Monte Carlo protocols, bounds and experiments on simulated data.

This package sits on top of the library: it may import ``vinkit.init``, ``vinkit.estimation``,
``vinkit.sim`` and ``vinkit.eval``; only ``vinkit.cli``, ``scripts/``, ``benchmarks/`` and the
tests import it (the library packages never do, see ``tests/test_layers.py``).

Closed form (Martinelli FnT 2013 Ch. 3-4, ICRA 2011 Sec. VI):

* :mod:`~vinkit.studies.closed_form_protocols`: one Monte Carlo trial of FnT Sec. 3.3 (Table 3.2),
  ICRA Sec. VI.B and FnT Table 4.1 (outliers), a plain function of its seed;
* :mod:`~vinkit.studies.closed_form_bounds`: the Cramer-Rao bound (:mod:`vinkit.init.bounds`) of
  one such trial, with an exact IMU and exact extrinsics;
* :mod:`~vinkit.studies.closed_form_mc`: mean-error tables and the FnT Fig. 3.1 figure from a
  trials table (``vinkit closed-form mc``, ``scripts/closed_form_mc.py``).

EKFs (ICRA 2011 Sec. VI.C, FnT 2013 Sec. 3.4; ``vinkit ekf``):

* :mod:`~vinkit.studies.ekf_scenarios`: the simulated scenarios of ICRA Sec. VI.A and FnT
  Sec. 3.3.1-3.3.2 / 3.4.1;
* :mod:`~vinkit.studies.ekf_studies`: full-state vs observable-mode EKF (ICRA Fig. 5-6) and the
  closed-form initialization study (FnT Fig. 3.2), with the posterior Cramer-Rao bound;
* :mod:`~vinkit.studies.ekf_plots`: their figures.
"""
