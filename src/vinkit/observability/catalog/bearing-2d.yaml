# Not from the papers: a unicycle (FnT eq. 2.8) that measures the bearing of a landmark at the
# origin in its own frame, atan2(y, x) - theta.  Known answer (by hand): rotating the plane about
# the landmark, (x, y, theta) -> (R_a (x, y), theta + a), maps trajectories to trajectories and
# keeps the bearing, so w = [-y, x, 1] is a symmetry; with the speed known, the range and the
# relative heading are observable and it is the only one (rank 2).
name: bearing-2d
description: "Unicycle with the bearing (atan2) of a landmark at the origin (own test case): rotation about the landmark unobservable."
state: [x, y, theta]
inputs: {known: [v, omega], unknown: []}
dynamics:
  x: "v*cos(theta)"
  y: "v*sin(theta)"
  theta: "omega"
outputs: {h_b: "atan2(y, x) - theta"}
checks:
  range: "sqrt(x^2 + y^2)"
  log_range: "log(x^2 + y^2)"
  relative_heading: "atan2(y, x) - theta"
  x: x
  theta: theta
