# Simulated stand-in for Section V-D, Fig. 8: the fan's wind (1.8 - 2.3 m/s) with
# the wind model of Appendix A (eq. 28-30). With C_f = 1 such a wind pushes a
# vehicle at rest with about 0.2 - 0.23 of its weight. The fan's direction is not
# given; each run draws one (seeded), and the phase of the 30 s oscillation. The
# vehicle hovers 10 s in the wind before the landing starts, as in front of a fan.
# Drawn per seed (reproduce_paper flies 20 seeds): wind speed, mean direction and
# oscillation phase. No measurement block: the pad is stationary and the
# OptiTrack's millimetre noise is small beside the centimetres of wind error, so
# the planner gets the true pad (the goal tracker would cost 3-4 times the CPU of
# a run; the moving pads fly with it).
name: vd_wind
description: >-
  Stationary goal [0, 1.05, 0] from a hover at [0, 0, 2] in a 1.8 - 2.3 m/s wind
  (speed drawn per run) blowing from the simulation start; the landing starts
  after 10 s of hover in it.
paper:
  section: V-D
  figure: 8
  final_error_cm: {noa: 11.62, otsa: 3.09}
vehicle:
  start: [0.0, 0.0, 2.0]
pad:
  start: [0.0, 1.05, 0.0]
trigger:
  type: time
  time: 10.0
disturbances:
  - type: wind
    speed: [1.8, 2.3]
    direction: random
    clock: simulation
    time_offset: [0.0, 30.0]
runs: 3
seed: 200
