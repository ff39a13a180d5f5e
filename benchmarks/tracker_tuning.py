"""
Tracker tuning figures for docs/tuning.md: a pad at 0.4 m/s along y, then a dead stop.

100 Hz poses with seeded Gaussian noise, core GoalTracker with the defaults except
the process noise and measurement noise of each row. Prints a markdown table: the
x-components' error standard deviations over t = 5-10 s, and the first time after
the stop at which the velocity estimate is below 0.04 m/s.
"""

import numpy as np

from dmp_otsa_ros.core.tracking import GoalTracker, TrackerParams


def row(q: float, sigma: float) -> str:
    rng = np.random.default_rng(2)
    tracker = GoalTracker(TrackerParams(process_noise=q, measurement_noise=sigma))
    vel_err, pos_err, settle = [], [], None
    for k in range(2000):
        t = k * 0.01
        pos = np.array([0.0, 0.4 * min(t, 10.0), 0.0])
        tracker.update(t, pos + rng.normal(0.0, sigma, 3), 0.0, now=t)
        est = tracker.predict(t)
        if est is None:
            continue
        if 5.0 < t < 10.0:
            vel_err.append(est.velocity - [0.0, 0.4, 0.0])
            pos_err.append(est.position - pos)
        if t >= 10.0 and settle is None and abs(est.velocity[1]) < 0.04:
            settle = t - 10.0
    return (f'| {q} | {sigma} | {np.std(np.array(vel_err)[:, 0]):.3f} | '
            f'{np.std(np.array(pos_err)[:, 0]):.4f} | {settle:.2f} |')


def main():
    print('| process_noise | pose noise (m) | velocity error std (m/s) | position error std (m)'
          ' | first time the velocity is below 0.04 m/s after the stop (s) |')
    print('|---|---|---|---|---|')
    for q in (0.05, 0.1, 0.2, 0.5, 1.0):
        for sigma in (0.005, 0.02):
            print(row(q, sigma))


if __name__ == '__main__':
    main()
