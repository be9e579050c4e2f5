"""Estimators: the sliding-window VIO (`vinkit.estimation.vio`) and the EKFs (`vinkit.estimation.ekf`)."""
