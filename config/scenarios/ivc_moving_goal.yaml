# Paper Section IV-C, Fig. 5 (OTSA) and Fig. 6 (NOA): landing on a moving goal.
# The pad (60 x 90 cm) is taken to be towed lengthwise: its long side along its
# motion (yaw = pi/2), so it is 0.6 m wide across the push (x).
# Drawn per seed (reproduce_paper flies 20 seeds): the push's start phase,
# uniform in [0.04, 0.06] around the paper's s = 0.05, and the pad-pose noise and
# dropouts of the measurement block (as the V-E files: 2 mm, 0.005 rad, 1 % of the
# 100 Hz samples start a 0.1 s dropout). With the block, reproduce_paper flies the
# planner on the goal tracker's estimate of those poses (run_scenario(...,
# tracker=True)), as the ROS graph always does. Force, duration, pad path and
# trigger are the paper's single values.
name: ivc_moving_goal
description: >-
  The pad starts at [-1, -3, 0] moving at [0, 0.4, 0] m/s; the vehicle hovers at
  [0, 0, 2] and starts the landing when the pad reaches [-1, 0, 0]; F = [2, 0, 0] N
  acts for 2 s from s = 0.05; the maneuver ends at s = 0.01.
paper:
  section: IV-C
  figure: [5, 6]
  result: {noa: misses the pad, otsa: lands on the pad}
vehicle:
  start: [0.0, 0.0, 2.0]
pad:
  start: [-1.0, -3.0, 0.0]
  velocity: [0.0, 0.4, 0.0]
  length: 0.9
  width: 0.6
  yaw: 1.5707963267948966
trigger:
  type: pad_reaches
  position: [-1.0, 0.0, 0.0]
  tolerance: 0.02
  timeout: 30.0
disturbances:
  - type: impulse
    force: [2.0, 0.0, 0.0]
    duration: 2.0
    start_phase: [0.04, 0.06]      # the paper's 0.05 +- 0.01, drawn per seed
measurement:                       # pad sensor noise, drawn per seed
  rate_hz: 100.0
  position_std: 0.002
  yaw_std: 0.005
  dropout_probability: 0.01
  dropout_duration: 0.1
runs: 1
seed: 0
