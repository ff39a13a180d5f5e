# Simulated stand-in for Section V-D, Fig. 8: the fan's wind (1.8 - 2.3 m/s) with
# the wind model of Appendix A (eq. 28-30). With C_f = 1 such a wind pushes a
# vehicle at rest with about 0.2 - 0.23 of its weight. The fan's direction is not
# given; each run draws one (seeded), and the phase of the 30 s oscillation. The
# vehicle hovers 10 s in the wind before the landing starts, as in front of a fan.
# Drawn per seed (reproduce_paper flies 20 seeds): wind speed, mean direction and
# oscillation phase, and the pad-pose noise and dropouts of the measurement block
# (the OptiTrack of Section V-C at 100 Hz: 2 mm, 0.005 rad, 1 % of the samples
# start a 0.1 s dropout); with the block, reproduce_paper flies the planner on the
# goal tracker's estimate (run_scenario(..., tracker=True)), as in the ROS graph.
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
measurement:                       # pad sensor noise, drawn per seed
  rate_hz: 100.0
  position_std: 0.002
  yaw_std: 0.005
  dropout_probability: 0.01
  dropout_duration: 0.1
runs: 3
seed: 200
