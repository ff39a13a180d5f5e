# Paper Section IV-B, Fig. 4: wind (Appendix A, eq. 28-30, Table I right) at
# F/mg = 0 ... 1 in steps of 0.2, a random mean direction each run, 5 runs per
# level and method. The paper does not give start and goal for this test; we use
# those of the impulse test (Section IV-B): y0 = [0, 0, 2], g = [-2, 2, 0].
# "Applied throughout the flight": the wind blows from the simulation start and
# the vehicle hovers in it for 10 s (its integrators settle) before the landing
# starts. The phase of the wind's 30 s oscillation at that moment is not given
# either; each run draws it (time_offset), as it draws the mean direction. One
# seed gives OTSA and NOA the same wind. Drawn per seed (reproduce_paper flies 20
# seeds a level): the mean direction and the oscillation phase. The paper's
# simulation gave the planner the true goal: no measurement block, the true pad.
name: ivb_wind_sweep
description: >-
  Stationary goal [-2, 2, 0] from a hover at [0, 0, 2] in wind whose mean force on
  the vehicle at rest is F/mg times its weight (v_mag = (F/mg) g / C_f), blowing
  from the simulation start; the landing starts after 10 s of hover in it; seeded
  random mean direction and oscillation phase per run.
paper:
  section: IV-B
  figure: 4
vehicle:
  start: [0.0, 0.0, 2.0]
pad:
  start: [-2.0, 2.0, 0.0]
trigger:
  type: time
  time: 10.0
disturbances:
  - type: wind
    force_ratio: 0.0
    direction: random
    a_v: 0.1
    a_phi_deg: 30.0
    period: 30.0
    c_f: 1.0
    clock: simulation
    time_offset: [0.0, 30.0]
sweep:
  field: wind.force_ratio
  values: [0.0, 0.2, 0.4, 0.6, 0.8, 1.0]
runs: 5
seed: 100
