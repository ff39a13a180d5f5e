# Paper Section IV-B, Fig. 3: stationary goal, one impulsive push.
# Drawn per seed (reproduce_paper flies 20 seeds): the push's start phase,
# uniform in [0.18, 0.22] around the paper's s = 0.2 (the timing jitter of a real
# push). Force, duration, start and goal are the paper's single values. The pad is
# stationary and the paper's simulation gave the planner the true goal, so there
# is no measurement block: the planner gets the true pad.
name: ivb_impulse
description: >-
  Hover at y0 = [0, 0, 2], land on the stationary goal [-2, 2, 0]; F = [-1, 1, 0] N
  acts for 3 s from the moment the phase falls to s = 0.2; the maneuver ends at
  s = 0.01 (planner s_end).
paper:
  section: IV-B
  figure: 3
  final_error_cm: {noa: 17.55, otsa: 3.48}
vehicle:
  start: [0.0, 0.0, 2.0]
  yaw: 0.0
pad:
  start: [-2.0, 2.0, 0.0]
trigger:
  type: immediate
disturbances:
  - type: impulse
    force: [-1.0, 1.0, 0.0]
    duration: 3.0
    start_phase: [0.18, 0.22]      # the paper's 0.2 +- 0.02, drawn per seed
runs: 1
seed: 0
