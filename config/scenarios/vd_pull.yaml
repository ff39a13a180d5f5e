# Simulated stand-in for Section V-D, Fig. 9: a demonstrator pulls a rope tied to
# the vehicle with 15 - 25 N for 2 s at a random moment (when the phase falls to a
# drawn value in [0.1, 0.8]).
# Changed 2026-12-16: this was a constant 15 - 25 N force for 2 s (type: impulse),
# 1.8 - 2.9x what the 30 deg tilt limit can resist, which dragged the vehicle tens
# of metres. It is now the rope itself (type: tether, docs/simulation.md "The rope
# (tether) stand-in"): the demonstrator 2 - 3 m from the pad hauls in 0.4 m of rope,
# pulling with at most the drawn 15 - 25 N, holds, and lets go after 2 s.
name: vd_pull
description: >-
  Stationary goal [0, 1.05, 0] from a hover at [0, 0, 2]; one 2 s rope pull of
  at most 15 - 25 N by a demonstrator 2 - 3 m from the pad, at a random phase.
paper:
  section: V-D
  figure: 9
  final_error_cm: {noa: 42.05, otsa: 1.66}
vehicle:
  start: [0.0, 0.0, 2.0]
pad:
  start: [0.0, 1.05, 0.0]
disturbances:
  - type: tether
    pull_force: [15.0, 25.0]      # N, the gauge's 15 - 25 N: the most the hand pulls with
    anchor_distance: [2.0, 3.0]   # m, where the demonstrator stands (horizontal)
    anchor_direction_deg: [-180.0, 180.0]   # any side (the paper: a random direction)
    anchor_height: 1.0            # m, the hand at waist height
    anchor_around: pad_start      # ... from the pad
    duration: 2.0                 # s, the paper's pull
    start_phase: [0.1, 0.8]
    stiffness: 1000.0             # N/m, rope and arm: 2 cm of stretch at 20 N
    damping: 10.0                 # N s/m
    slack: 0.1                    # m, the rope hangs loose until the pull
    haul_speed: 1.0               # m/s, a brisk tug
    haul_length: 0.4              # m hauled in: the rope draws the vehicle <= 0.3 m
runs: 3
seed: 300
