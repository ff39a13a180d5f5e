# goal_tracker_node parameters: the constant-velocity Kalman filter over goal/pose
# (dmp_otsa_ros/core/tracking.py holds the same defaults and the ranges; a test
# keeps the two equal). Tuning advice: README, "goal_tracker_node".
goal_tracker_node:
  ros__parameters:
    # filter
    process_noise: 0.2          # m/s^2/sqrt(Hz), white-noise acceleration of the pad
    measurement_noise: 0.01     # m, standard deviation of one pose position
    yaw_process_noise: 0.5      # rad/s^2/sqrt(Hz), of the pad heading
    yaw_measurement_noise: 0.05 # rad, standard deviation of one pose yaw
    initial_velocity_std: 1.0   # m/s, velocity uncertainty when a track starts
    # gating and loss
    gate: 5.0                   # Mahalanobis gate on the position innovation (sigmas)
    reinit_count: 5             # consistent poses that start / re-initialise a track
    timeout: 0.5                # s without an accepted pose: stop publishing (goal lost)
    max_stamp_lead: 0.2         # s, poses stamped further ahead of the clock are refused
    # output
    publish_rate_hz: 50.0       # Hz, goal/odometry predicted to the node's now
    frame_id: "map"             # goal/pose must be in it; header of goal/odometry
    child_frame_id: "landing_pad"  # pad frame: the twist of goal/odometry is expressed in it
