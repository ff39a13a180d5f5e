# Simulated stand-in for Section V-E, Fig. 1: the moving pad of ve_moving.yaml and a
# rope pull as in vd_pull.yaml (15 - 25 N, 2 s, random direction and phase).
# Changed 2026-12-16: the pull was a constant 15 - 25 N force for 2 s (type:
# impulse), beyond the airframe's 30 deg tilt limit: it dragged the vehicle tens of
# metres. It is now the rope of vd_pull.yaml (type: tether, docs/simulation.md "The
# rope (tether) stand-in"), the demonstrator standing 2 - 3 m from where the vehicle
# hovers (it descends almost straight down onto the passing pad).
name: ve_moving_pull
description: >-
  The moving pad of ve_moving with one 2 s rope pull of at most 15 - 25 N by a
  demonstrator 2 - 3 m from the vehicle's hover, at a random phase in [0.1, 0.8].
paper:
  section: V-E
  figure: 1
  result: {otsa: lands on the pad}
vehicle:
  start: [1.5, 1.0, 2.0]
pad:
  start: [-1.5, 1.0, 0.0]
  segments:
    - {duration: 2.0, velocity: [0.1, 0.0, 0.0]}
    - {duration: 6.0, velocity: [0.2, 0.0, 0.0]}
    - {duration: 4.0, velocity: [0.15, 0.0, 0.0]}
    - {duration: inf, velocity: [0.2, 0.0, 0.0]}
  length: 0.9
  width: 0.6
  yaw: 0.0
  max_speed: 0.2
trigger:
  type: pad_within
  distance: 1.5
  timeout: 60.0
measurement:
  rate_hz: 100.0
  position_std: 0.002
  yaw_std: 0.005
  dropout_probability: 0.01
  dropout_duration: 0.1
disturbances:
  - type: tether
    pull_force: [15.0, 25.0]      # N, the gauge's 15 - 25 N: the most the hand pulls with
    anchor_distance: [2.0, 3.0]   # m, where the demonstrator stands (horizontal)
    anchor_direction_deg: [-180.0, 180.0]   # any side (the paper: a random direction)
    anchor_height: 1.0            # m, the hand at waist height
    anchor_around: vehicle_start  # ... from the hover point
    duration: 2.0                 # s, the paper's pull
    start_phase: [0.1, 0.8]
    stiffness: 1000.0             # N/m, rope and arm: 2 cm of stretch at 20 N
    damping: 10.0                 # N s/m
    slack: 0.1                    # m, the rope hangs loose until the pull
    haul_speed: 1.0               # m/s, a brisk tug
    haul_length: 0.4              # m hauled in: the rope draws the vehicle <= 0.3 m
runs: 3
seed: 500
