# dynamics_node parameters: the simulated airframe (ArduPilot-like position
# controller, 1.5 kg quadrotor) and the landing pad. Ranges and meanings: the
# parameter descriptors (ros2 param describe /dynamics_node <name>) and the README.
dynamics_node:
  ros__parameters:
    # A scenario file path, or a name in config/scenarios/ (ivb_impulse,
    # ivc_moving_goal, ...); "none": the world of the parameters further down.
    scenario: "ivb_impulse"
    seed: -1                   # -1: the scenario's seed
    rate_hz: 100.0             # Hz, odometry rate and simulated-time tick
    physics_hz: 500.0          # Hz, physics integration
    # Simulated time: publish /clock and let the other nodes run with use_sim_time.
    publish_clock: false
    real_time_factor: 1.0      # simulated s per wall s (with publish_clock)
    lockstep: true             # wait for the planner's setpoint of every tick
    lockstep_timeout: 0.1      # s (wall), longest such wait
    setpoint_rate_hz: 100.0    # Hz, the planner's rate_hz (lockstep expects one setpoint per 1/rate)
    setpoint_timeout: 3.0      # s, then hold the last setpoint position (GUID_TIMEOUT)
    on_done: "land"            # after the planner's DONE: "land" (ArduPilot LAND mode) or "none"
    frame_id: "map"
    child_frame_id: "base_link"
    # The world when scenario is "none"
    vehicle_start: [0.0, 0.0, 2.0]   # m, hover start (ENU)
    vehicle_yaw: 0.0                 # rad
    pad_start: [-1.0, 1.0, 0.0]      # m, pad top centre at t = 0
    pad_velocity: [0.0, 0.0, 0.0]    # m/s
    pad_yaw: 0.0                     # rad, heading of the pad's 0.9 m side
    push_force: [0.0, 0.0, 0.0]      # N, impulse (all 0: none)
    push_duration: 2.0               # s
    push_start_phase: 0.2            # the impulse starts when the phase falls to this
    wind_speed: 0.0                  # m/s, mean wind (eq. 28; 0: none)
    wind_direction_deg: 0.0          # deg, direction it blows towards
    pose_rate_hz: 100.0              # Hz, goal/pose rate
    pose_noise_std: 0.0              # m, goal/pose position noise
    pose_dropout_probability: 0.0    # chance that a goal/pose sample is lost
