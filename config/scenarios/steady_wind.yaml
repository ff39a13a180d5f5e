# Beyond the paper (issue 13): the IV-B landing in a steady 3 m/s wind. No
# oscillation (A_v = 0, A_phi = 0): the wind of eq. 28-30 at a constant speed from
# a direction drawn per run. With C_f = 1 a 3 m/s wind pushes a vehicle at rest
# with F/mg = 3 / 9.81 = 0.31 of its weight: within the airframe's authority
# (tan 30 deg = 0.58). The vehicle hovers 10 s in it before the landing starts.
# This is also the wind flown on ArduPilot SITL (docs/sitl.md, SIM_WIND_SPD = 3).
name: steady_wind
description: >-
  Stationary goal [-2, 2, 0] from a hover at [0, 0, 2] in a steady 3 m/s wind
  blowing from the simulation start from a direction drawn per run; the landing
  starts after 10 s of hover in it.
vehicle:
  start: [0.0, 0.0, 2.0]
pad:
  start: [-2.0, 2.0, 0.0]
trigger:
  type: time
  time: 10.0
disturbances:
  - type: wind
    speed: 3.0
    direction: random
    a_v: 0.0
    a_phi_deg: 0.0
    clock: simulation
runs: 3
seed: 600
