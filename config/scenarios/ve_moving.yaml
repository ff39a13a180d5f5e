# Simulated stand-in for Section V-E, Fig. 10: the TurtleBot pad driven by joystick
# in a straight line at up to 0.2 m/s; the vehicle hovers at [1.5, 1.0, 2.0] and
# starts the landing when the pad is within 1.5 m (horizontally).
# Drawn per seed (reproduce_paper flies 20 seeds): the pad-pose noise and dropouts
# of the measurement block; with it, reproduce_paper flies the planner on the goal
# tracker's estimate (run_scenario(..., tracker=True)), as in the ROS graph. The
# joystick-like pad path is the same in every run.
name: ve_moving
description: >-
  Pad from [-1.5, 1.0, 0] along +x in joystick-like pieces (0.1, 0.2, 0.15, 0.2 m/s);
  landing from [1.5, 1.0, 2.0] once the pad is within 1.5 m; no disturbance.
paper:
  section: V-E
  figure: 10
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
runs: 1
seed: 400
