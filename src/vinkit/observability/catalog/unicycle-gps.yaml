# FnT Sec. 2.3.1: unicycle (eq. 2.8) with a GPS giving its position (eq. 2.9).
# Expected (Sec. 2.3.2): the whole state is observable with first-order Lie derivatives.
name: unicycle-gps
description: "Unicycle with GPS position (FnT Sec. 2.3.1, eq. 2.8-2.9): fully observable."
state: [x, y, theta]
inputs: {known: [v, omega], unknown: []}
dynamics:
  x: "v*cos(theta)"
  y: "v*sin(theta)"
  theta: "omega"
outputs: {h_x: x, h_y: y}
checks: {heading: theta}
