"""
The plan, visible: what planner_node shows on ``planner/path`` and ``planner/markers``.

No ROS here. :data:`PLAN_VIEW_SPECS` are planner_node's display parameters (off by
default); :func:`plan_view` collects at a time what the messages show:

* the path: the rest of the maneuver rolled out from the current DMP state with
  the current tau, as it would fly if nothing disturbed it
  (:meth:`~dmp_otsa_ros.core.supervisor.Supervisor.remaining_path`; LANDING only);
* the pad (its estimate, and ``pad_size`` for the drawing), the setpoint, and the
  vehicle with its error circle (radius e_t, the filtered tracking error of eq. 23).

Cost (benchmarks/plan_rollout.py, the project's 2-core VM, 2026-12-16): a
supervisor tick while LANDING takes 0.02 ms (median); the rollout of a whole
maneuver 3.6 ms at ``plan_step`` 0.02 s and 1.5 ms at 0.05 s (the default), that
is 15-35 % of a 10 ms tick, and the whole publication (rollout, Path, markers)
2.4 ms median at 0.05 s. So it never runs inside the tick: planner_node
computes it on its own timer at ``plan_rate_hz`` (2 Hz: about 0.5 % of a core).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping, Optional

import numpy as np

from .params import ParamSpec

__all__ = ['PLAN_VIEW_SPECS', 'PlanView', 'plan_view']

_SPECS = (
    ParamSpec('publish_plan', False, 'bool',
              'publish planner/path (the remaining maneuver) and planner/markers (pad, '
              'setpoint, error circle) for RViz / Foxglove'),
    ParamSpec('plan_rate_hz', 2.0, 'float', 'rate of planner/path and planner/markers (on '
              'their own timer, not in the tick)', 0.2, 20.0, unit='Hz'),
    ParamSpec('plan_step', 0.05, 'float', 'time step of the rolled-out path (its points are '
              'this far apart in time)', 0.005, 0.5, unit='s'),
    ParamSpec('pad_size', 1.0, 'float', 'side of the square pad drawn in planner/markers '
              '(display only)', 0.05, 20.0, unit='m'),
)
#: name -> ParamSpec of planner_node's display parameters.
PLAN_VIEW_SPECS: Mapping[str, ParamSpec] = {spec.name: spec for spec in _SPECS}


@dataclass(frozen=True)
class PlanView:
    """What the plan messages show at ``stamp`` (ENU ``map``, SI); None where unknown."""

    stamp: float
    path: Optional[np.ndarray]         # (n, 3) remaining maneuver, first row = the setpoint
    path_yaw: Optional[np.ndarray]     # (n,) rad
    setpoint: Optional[np.ndarray]     # (3,)
    pad: Optional[np.ndarray]          # (3,)
    pad_yaw: float
    vehicle: Optional[np.ndarray]      # (3,)
    error: float                       # e_t (m): the error circle's radius


def plan_view(supervisor, now: float, step: float = 0.05) -> PlanView:
    """Collect the plan of ``supervisor`` at ``now`` (s) (module docstring)."""
    rolled = supervisor.remaining_path(now, step)
    pad = supervisor.pad_estimate(now)
    command = supervisor.last_command
    return PlanView(stamp=now, path=None if rolled is None else rolled[0],
                    path_yaw=None if rolled is None else rolled[1],
                    setpoint=None if command is None else np.array(command.position),
                    pad=None if pad is None else np.array(pad[0]),
                    pad_yaw=0.0 if pad is None else float(pad[2]),
                    vehicle=supervisor.vehicle_position,
                    error=float(supervisor.planner.error) if supervisor.planner.outcome
                    is not None else 0.0)
