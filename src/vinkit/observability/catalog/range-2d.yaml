# Not from the papers: a unicycle (FnT eq. 2.8) that measures its squared range to a beacon at the
# origin (the range sensor of [34] in the FnT paper).  Known answer: the range and the heading
# relative to the beacon direction are observable, the rotation of the whole plane about the beacon
# is not, i.e. the single symmetry is w = [-y, x, 1].
name: range-2d
description: "Unicycle with range to a beacon at the origin (own test case): rotation about the beacon unobservable."
state: [x, y, theta]
inputs: {known: [v, omega], unknown: []}
dynamics:
  x: "v*cos(theta)"
  y: "v*sin(theta)"
  theta: "omega"
outputs: {h_r: "x^2 + y^2"}
checks:
  range: "sqrt(x^2 + y^2)"
  bearing_cos: "(x*cos(theta) + y*sin(theta))/sqrt(x^2 + y^2)"
  x: x
  theta: theta
