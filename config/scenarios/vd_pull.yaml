# Simulated stand-in for Section V-D, Fig. 9: a demonstrator pulls a rope tied to
# the vehicle with 15 - 25 N for 2 s at a random moment. Modelled as a constant
# horizontal force of a drawn size and direction, started when the phase falls to
# a drawn value in [0.1, 0.8] (from early to late in the maneuver).
name: vd_pull
description: >-
  Stationary goal [0, 1.05, 0] from a hover at [0, 0, 2]; one 2 s pull of
  15 - 25 N in a random horizontal direction at a random phase.
paper:
  section: V-D
  figure: 9
  final_error_cm: {noa: 42.05, otsa: 1.66}
vehicle:
  start: [0.0, 0.0, 2.0]
pad:
  start: [0.0, 1.05, 0.0]
disturbances:
  - type: impulse
    magnitude: [15.0, 25.0]
    direction: random_horizontal
    duration: 2.0
    start_phase: [0.1, 0.8]
runs: 3
seed: 300
