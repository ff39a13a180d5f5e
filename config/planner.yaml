# planner_node parameters. The DMP values are the paper's Table I; the
# demonstration is Section IV-B's prescribed landing. The same defaults live in
# dmp_otsa_ros/core/params.py (a test keeps the two equal). Ranges: README.
planner_node:
  ros__parameters:
    # DMP (Table I)
    alpha_y: 25.0          # spring gain
    beta_y: 6.25           # alpha_y = 4 beta_y: critically damped
    alpha_x: 4.6052        # ln(100): s = 0.01 at t = tau
    n_basis: 300           # Gaussian kernels
    kappa_tau: 10.0        # 1/s, tau follows tau_g (eq. 21)
    k_c: 150.0             # s/m^2, OTSA error gain (eq. 22)
    alpha_e: 0.98          # error low-pass factor per 1/rate_hz step (eq. 23)
    tau_g_max: 8.0         # m, upper bound of ||g - y0|| in tau_g (eq. 16, 22)
    tau_g_min: 1.732       # m, lower bound of ||g - y0|| (= ||g_d - y0_d||)
    rate_hz: 100.0         # Hz
    s_end: 0.01            # the maneuver ends at this phase
    mode: "otsa"           # "otsa", "noa" (the baseline without error adaptation) or "robust" (DMP-OTSA-R, docs/robust.md)
    # The demonstration (Section IV-B)
    demo_start: [0.0, 0.0, 0.0]
    demo_goal: [1.0, 1.0, 1.0]
    demo_duration: 4.83    # s
    demo_tm_ratio: 0.5     # T_m = T / 2
    demo_ts_ratio: 0.1     # T_s = T / 10
    # Safety the paper does not have
    tau_max: 60.0          # s, a larger tau ends the maneuver as CEILING (abort)
    duration_max: 120.0    # s, a longer maneuver ends as CEILING (abort)
    max_step: 0.1          # s, the most one late tick integrates; a longer gap pauses the maneuver
    # DMP-OTSA-R (mode "robust" only; docs/robust.md)
    lag_time: 3.0          # s, T_b: integral time of the horizontal lag compensation
    lag_max: 0.5           # m, the largest lag compensation
    lag_error_max: 0.5     # m, a larger horizontal residual is a push: not integrated
    lag_gain: 0.5          # K_b, proportional part of the lag compensation
    transient_time: 4.0    # s, T_r: tau adapts to the residual less its low-pass of this time constant
    tau_growth_max: 3.0    # tau_g at most this times its distance term
    max_residual: 1.0      # m, a larger horizontal residual ends the maneuver as OFF_TRACK (abort)
    yaw_mode: "hold"       # "hold" the start yaw, or turn to the "pad" heading
    # planner_node (the supervisor around the core; see README "planner_node")
    trigger: "service"        # "service": start on planner/start; "radius": when the pad comes within trigger_radius
    trigger_radius: 1.0       # m, horizontal pad-vehicle distance for trigger "radius"
    vehicle_timeout: 0.3      # s without vehicle/odometry: data lost (abort while LANDING)
    goal_timeout: 0.3         # s without goal/odometry: data lost (abort while LANDING)
    max_goal_jump: 0.5        # m, a larger jump of the pad estimate aborts (LANDING) or freezes the hold (DONE)
    hold: "position"          # on abort hold at the vehicle "position", or "above_pad"
    hold_height: 1.0          # m above the pad for hold "above_pad"
    hold_speed: 0.5           # m/s of the path to the above_pad hold
    abort_on_mode_change: true  # abort when the autopilot leaves guided_mode or vehicle/guided is false (pilot take-over), releasing the hold
    guided_mode: "GUIDED"     # the flight mode name that means "ours"
