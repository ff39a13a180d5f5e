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
    mode: "otsa"           # "otsa" or "noa" (the baseline without error adaptation)
    # The demonstration (Section IV-B)
    demo_start: [0.0, 0.0, 0.0]
    demo_goal: [1.0, 1.0, 1.0]
    demo_duration: 4.83    # s
    demo_tm_ratio: 0.5     # T_m = T / 2
    demo_ts_ratio: 0.1     # T_s = T / 10
    # Safety the paper does not have
    tau_max: 60.0          # s, a larger tau ends the maneuver as CEILING (abort)
    duration_max: 120.0    # s, a longer maneuver ends as CEILING (abort)
    yaw_mode: "hold"       # "hold" the start yaw, or turn to the "pad" heading
