# FnT Sec. 2.5.2: the same unicycle when the linear speed v is an unknown input (eq. 2.17).
# Expected: with v added to the state, L^0 h_x, L^0 h_y, L^1_0 h_x, L^1_0 h_y span the whole
# extended state [x, y, theta, v], so the state is observable from GPS alone.
name: unicycle-gps-unknown-v
description: "Unicycle with GPS, unknown linear speed (FnT Sec. 2.5.2, eq. 2.17): observable."
state: [x, y, theta]
inputs: {known: [omega], unknown: [v]}
dynamics:
  x: "v*cos(theta)"
  y: "v*sin(theta)"
  theta: "omega"
outputs: {h_x: x, h_y: y}
checks: {heading: theta}
max_order: 2
