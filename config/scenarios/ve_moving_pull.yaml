# Simulated stand-in for Section V-E, Fig. 1: the moving pad of ve_moving.yaml and a
# rope pull as in vd_pull.yaml (15 - 25 N, 2 s, random direction and phase).
name: ve_moving_pull
description: >-
  The moving pad of ve_moving with one 2 s pull of 15 - 25 N in a random horizontal
  direction at a random phase in [0.1, 0.8].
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
  - type: impulse
    magnitude: [15.0, 25.0]
    direction: random_horizontal
    duration: 2.0
    start_phase: [0.1, 0.8]
runs: 3
seed: 500
