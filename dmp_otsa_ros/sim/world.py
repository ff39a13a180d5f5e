"""
The simulated world stepped from outside: airframe, controller, pad, disturbances.

:class:`SimWorld` does no I/O and keeps its own clock, so the ROS-free runner
(:mod:`.runner`) and ``dynamics_node`` drive it the same way::

    world = SimWorld.from_scenario(load_scenario(path), seed=3)
    world.set_setpoint(position, velocity, acceleration, yaw)   # when one arrives
    world.start_maneuver()          # disturbance clock starts (planner/start)
    world.set_phase(s)              # planner phase, starts phase-triggered pushes
    world.tick(0.01)                # one controller tick (s): physics at 500 Hz
    world.step(0.002)               # or one physics step (s)
    world.position, world.velocity, world.attitude_xyzw(), world.pad_position()

Before :meth:`set_setpoint` is called the controller holds the start position.
"""

from __future__ import annotations

import math

import numpy as np

from ..core.params import check_finite_vector
from .controller import ArduCopterGains, PositionController
from .disturbances import DisturbanceModel
from .pad import LandingPad, PadPath
from .quadrotor import Quadrotor, QuadrotorParams

__all__ = ['SimWorld', 'LAND_SPEED']

#: Descent speed of ArduPilot's LAND mode (m/s): LAND_SPEED default, 50 cm/s.
LAND_SPEED = 0.5


class SimWorld:
    """
    One vehicle under an ArduPilot-like position controller, a pad and disturbances.

    Parameters
    ----------
    start : (3,) sequence
        Hover position at t = 0 (m, ENU).
    yaw : float
        Start heading (rad).
    pad : LandingPad, optional
        Stationary pad at the origin when omitted.
    disturbances : DisturbanceModel, optional
    vehicle : QuadrotorParams, optional
    gains : ArduCopterGains, optional

    """

    def __init__(self, start=(0.0, 0.0, 2.0), yaw: float = 0.0, pad: LandingPad | None = None,
                 disturbances: DisturbanceModel | None = None,
                 vehicle: QuadrotorParams | None = None, gains: ArduCopterGains | None = None):
        self.vehicle_params = vehicle if vehicle is not None else QuadrotorParams()
        self.pad = pad if pad is not None else LandingPad(PadPath((0.0, 0.0, 0.0)))
        self.disturbances = disturbances if disturbances is not None else DisturbanceModel()
        self.quad = Quadrotor(self.vehicle_params, start, yaw=yaw, hover=True, pad=self.pad)
        self.controller = PositionController(gains, self.vehicle_params)
        self.controller.set_target(start, yaw=yaw)
        self.maneuver_start_time = None
        self.phase = None
        self.external_force = (0.0, 0.0, 0.0)
        self._land = None              # (offset to the pad, target z, yaw) in LAND mode

    @classmethod
    def from_scenario(cls, scenario, seed: int | None = None,
                      vehicle: QuadrotorParams | None = None,
                      gains: ArduCopterGains | None = None) -> 'SimWorld':
        """Build the world of a :class:`~dmp_otsa_ros.sim.scenario.Scenario` (draws: ``seed``)."""
        vp = vehicle if vehicle is not None else QuadrotorParams()
        return cls(scenario.vehicle_start, scenario.vehicle_yaw, scenario.make_pad(),
                   scenario.make_disturbances(seed, vp.mass, vp.gravity), vp, gains)

    # -- inputs ----------------------------------------------------------------------

    def set_setpoint(self, position, velocity=(0.0, 0.0, 0.0), acceleration=(0.0, 0.0, 0.0),
                     yaw: float | None = None) -> None:
        """Give the controller a new position/velocity/acceleration setpoint (ENU, SI)."""
        self.controller.set_target(position, velocity, acceleration, yaw)

    def start_maneuver(self) -> None:
        """Start the landing maneuver now: the disturbance clock starts at zero."""
        self.maneuver_start_time = self.quad.time
        self.phase = 1.0
        self.disturbances.reset()
        self.disturbances.update(0.0, 1.0)

    def set_phase(self, s: float) -> None:
        """Take the planner's current phase (starts impulses triggered by phase)."""
        if self.maneuver_start_time is None:
            return
        self.phase = float(s)
        self.disturbances.update(self.time - self.maneuver_start_time, self.phase)

    def land(self, position, yaw: float) -> None:
        """
        Switch to a descent as ArduPilot's LAND mode flies it, from ``position``.

        From then on :meth:`land_tick` gives the controller the setpoint: the place
        of ``position`` relative to the (possibly moving) pad, descending at
        :data:`LAND_SPEED` until touchdown.
        """
        position = np.asarray(check_finite_vector('land position', position))
        self._land = (position - self.pad_position(), float(position[2]), float(yaw))

    @property
    def landing(self) -> bool:
        """True after :meth:`land` (until :meth:`cancel_land`)."""
        return self._land is not None

    def cancel_land(self) -> None:
        """Leave the LAND descent (a new maneuver takes over)."""
        self._land = None

    def land_tick(self, dt: float):
        """Move the LAND setpoint on by ``dt`` (s); return its (position, velocity)."""
        offset, z, yaw = self._land
        z -= LAND_SPEED * dt
        self._land = (offset, z, yaw)
        sp = self.pad_position() + offset
        sp[2] = max(z, self.pad.height - 0.5)
        vel = self.pad_velocity()
        vel[2] = -LAND_SPEED
        self.set_setpoint(sp, vel, yaw=yaw)
        return sp, vel

    # -- stepping --------------------------------------------------------------------

    def step(self, dt: float, setpoint=None) -> None:
        """Advance the physics by ``dt`` (s); ``setpoint`` = (pos, vel, acc, yaw) optional."""
        if setpoint is not None:
            self.set_setpoint(*setpoint)
        q = self.quad
        t0 = self.maneuver_start_time
        force = self.disturbances.force(None if t0 is None else q.time - t0, q._v, q.time, q._p)
        self.external_force = force
        ctl = self.controller
        lx, ly, thr = ctl.update(dt, q._p, q._v, q._a[2], q.cos_tilt)
        q.step(dt, (lx, ly), thr, force, ctl.target_yaw)

    def tick(self, dt: float, physics_hz: float = 500.0) -> None:
        """
        Advance one controller tick of ``dt`` s, as the runner and dynamics_node do.

        In the LAND descent its setpoint moves on first (:meth:`land_tick`); then the
        physics steps ``ceil(dt * physics_hz)`` equal sub-steps.
        """
        if self.landing and not self.landed:
            self.land_tick(dt)
        n = max(1, math.ceil(dt * physics_hz - 1e-9))
        for _ in range(n):
            self.step(dt / n)

    def advance(self, duration: float, dt: float) -> None:
        """Step ``round(duration / dt)`` times with step ``dt`` (s)."""
        for _ in range(max(1, int(round(duration / dt)))):
            self.step(dt)

    # -- read-outs -------------------------------------------------------------------

    @property
    def time(self) -> float:
        """Return the simulation clock, in seconds."""
        return self.quad.time

    @property
    def position(self) -> np.ndarray:
        return self.quad.position

    @property
    def velocity(self) -> np.ndarray:
        return self.quad.velocity

    @property
    def yaw(self) -> float:
        return self.quad.yaw

    @property
    def landed(self) -> bool:
        return self.quad.landed

    def attitude_xyzw(self) -> np.ndarray:
        """Vehicle attitude quaternion (x, y, z, w), FLU body in ENU."""
        return self.quad.attitude_xyzw()

    def pad_position(self, t: float | None = None) -> np.ndarray:
        return self.pad.position(self.time if t is None else t)

    def pad_velocity(self, t: float | None = None) -> np.ndarray:
        return self.pad.velocity(self.time if t is None else t)

    def finite(self) -> bool:
        """Tell whether the state is all finite numbers; False means a fault upstream."""
        q = self.quad
        return all(math.isfinite(v) for v in q._p + q._v) and math.isfinite(q.thrust)

    def hold(self, position=None) -> None:
        """Command a hold at ``position`` (default: where the vehicle is now)."""
        if position is None:
            p = self.position
        else:
            p = check_finite_vector('hold position', position)
        self.controller.set_target(p, yaw=self.controller.target_yaw)
