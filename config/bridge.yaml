# mavlink_bridge_node parameters. The same defaults live in
# dmp_otsa_ros/mavlink/config.py (a test keeps the two equal); ranges and units are in
# the parameter descriptors (ros2 param describe /mavlink_bridge_node <name>) and the README.
mavlink_bridge_node:
  ros__parameters:
    # Link (fixed at start-up)
    fcu_url: "udpin:127.0.0.1:14550"   # or "tcp:127.0.0.1:5760", "/dev/ttyACM0:921600"
    fcu_baud: 921600           # bit/s, serial ports whose fcu_url names no baud
    system_id: 1               # ours: the vehicle's own system id
    component_id: 191          # ours: MAV_COMP_ID_ONBOARD_COMPUTER
    target_system: 0           # 0: fly the first autopilot heard
    signing_key_file: ""       # MAVLink 2 signing key (64 hex chars); "" = no signing
    tick_rate_hz: 100.0        # Hz, link read / timers
    # Link health and streams
    heartbeat_rate_hz: 1.0     # Hz, our HEARTBEAT (MAV_TYPE_ONBOARD_CONTROLLER)
    link_timeout: 3.0          # s without autopilot heartbeat: link lost
    position_rate_hz: 50.0     # Hz, LOCAL_POSITION_NED (MAV_CMD_SET_MESSAGE_INTERVAL)
    attitude_rate_hz: 50.0     # Hz, ATTITUDE_QUATERNION
    extended_sys_state_rate_hz: 5.0   # Hz, EXTENDED_SYS_STATE (landed state)
    command_timeout: 1.0       # s, wait for COMMAND_ACK before resending
    command_retries: 3         # resends before a command fails
    # Frames and data freshness
    map_frame: "map"
    base_frame: "base_link"
    state_timeout: 0.5         # s, older position/attitude is not used
    # Setpoints out
    send_acceleration: true    # type_mask 0x0800 (pos+vel+acc+yaw); false: 0x09C0
    setpoint_timeout: 0.3      # s, watchdog: setpoints stopped -> watchdog_action
    watchdog_action: "hold"    # "hold" (GUIDED stop), "brake", "loiter", "land"
    limit_action: "clamp"      # "clamp" or "refuse" setpoints beyond the limits
    max_speed_xy: 2.0          # m/s
    max_speed_z: 1.0           # m/s
    max_accel: 3.0             # m/s^2
    fence_min: [-5.0, -5.0, -0.5]   # m, ENU map, geofence box
    fence_max: [5.0, 5.0, 4.0]      # m
    max_setpoint_distance: 2.0      # m from the vehicle, else refused (0: off)
    # Procedures
    takeoff_height: 1.5        # m, vehicle/takeoff (MAV_CMD_NAV_TAKEOFF, above home)
    takeoff_timeout: 20.0      # s
    on_done: "land"            # planner DONE: "land", "disarm" (descend, disarm on ground), "none"
    touchdown_speed: 0.3       # m/s, on_done "disarm" descent
    touchdown_timeout: 10.0    # s, then LAND mode
    # Motion capture to EKF3
    mocap_message: "vision_position_estimate"   # or "odometry", "none"
    mocap_quality: 0           # ODOMETRY quality (0 unknown .. 100 best)
    mocap_max_rate_hz: 50.0    # Hz, 0: every pose
    set_ekf_origin: false      # send SET_GPS_GLOBAL_ORIGIN on link up (no GPS indoors)
    ekf_origin: [0.0, 0.0, 0.0]   # latitude deg, longitude deg, altitude m AMSL
