# Paper Section IV-C, Fig. 5 (OTSA) and Fig. 6 (NOA): landing on a moving goal.
# The pad (60 x 90 cm) is taken to be towed lengthwise: its long side along its
# motion (yaw = pi/2), so it is 0.6 m wide across the push (x).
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
    start_phase: 0.05
runs: 1
seed: 0
