"""
Translational quadrotor dynamics with ground and landing-pad contact (numpy only).

The airframe is a point mass (the paper's m = 1.5 kg, Table I right) pushed by a
collective thrust along its body z axis, gravity and an external force:

    m p'' = T n(q) + F_ext - m g e_z,        n(q) = (q_x, q_y, 1) / sqrt(1 + |q|^2)

``q`` is the *lean vector*: the horizontal components of the thrust direction
divided by its vertical one, i.e. ``tan`` of the tilt resolved in the world
frame (ENU). With the vertical thrust component equal to the weight it gives the
horizontal acceleration ``g q``, which is how ArduPilot converts an acceleration
target to lean angles (``accel_NE_mss_to_lean_angles_rad``).

Actuation is modelled by two first-order responses, exact over a step:

* lean vector ``q`` -> its command with time constant ``tau_attitude`` = 0.15 s,
  ArduPilot Copter's attitude input shaping time constant (ATC_INPUT_TC default
  0.15 s); the lean command is clipped to ANGLE_MAX = 30 deg;
* thrust ``T`` -> ``throttle * T_max`` with ``tau_thrust`` = 0.05 s (motor and ESC
  spin-up), thrust linear in throttle (what ArduPilot's MOT_THST_EXPO curve
  linearisation aims at), ``T_max = thrust_to_weight * m g`` with a
  thrust-to-weight ratio of 2.0, so hover throttle is 0.5 (MOT_THST_HOVER, taken as
  already learned).

Contact: the ground is the plane z = 0; a :class:`~dmp_otsa_ros.sim.pad.LandingPad`
adds its top surface inside its rectangle. When the vehicle reaches a surface it
*touches down*: from then on it stays put on that surface (on a moving pad it is
carried with the pad, at a fixed offset) whatever the thrust, wind or pushes, as an
ArduPilot vehicle whose land detector has stopped the motors. So a landed vehicle
is never dragged by the wind and its landing error never changes afterwards.
``latch_on_touchdown=False`` lets it lift off again when the upward force exceeds
its weight.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..core.frames import wrap_pi
from ..core.params import check_finite_vector, check_number

__all__ = ['GRAVITY', 'QuadrotorParams', 'Quadrotor', 'lean_to_quaternion_xyzw']

#: Standard gravity (m/s^2), ArduPilot's GRAVITY_MSS.
GRAVITY = 9.80665


@dataclass(frozen=True)
class QuadrotorParams:
    """Physical constants of the simulated airframe (SI units)."""

    mass: float = 1.5               # kg, the paper's (Table I right)
    thrust_to_weight: float = 2.0   # T_max / (m g), dimensionless; hover throttle 1/2
    tau_attitude: float = 0.15      # s, lean response (ATC_INPUT_TC default 0.15 s)
    tau_thrust: float = 0.05        # s, collective thrust (motor) response
    angle_max_deg: float = 30.0     # deg, tilt limit (ANGLE_MAX default 3000 cdeg)
    gravity: float = GRAVITY        # m/s^2
    latch_on_touchdown: bool = True  # a landed vehicle stays put on its surface

    def __post_init__(self):
        check_number('mass', self.mass, 0.01, 1000.0)
        check_number('thrust_to_weight', self.thrust_to_weight, 1.01, 20.0)
        check_number('tau_attitude', self.tau_attitude, 1e-4, 5.0)
        check_number('tau_thrust', self.tau_thrust, 1e-4, 5.0)
        check_number('angle_max_deg', self.angle_max_deg, 1.0, 80.0)
        check_number('gravity', self.gravity, 0.1, 100.0)

    @property
    def weight(self) -> float:
        """Weight m g (N)."""
        return self.mass * self.gravity

    @property
    def thrust_max(self) -> float:
        """Largest collective thrust T_max (N)."""
        return self.thrust_to_weight * self.weight

    @property
    def hover_throttle(self) -> float:
        """Throttle in [0, 1] that balances the weight (MOT_THST_HOVER)."""
        return 1.0 / self.thrust_to_weight

    @property
    def lean_max(self) -> float:
        """Largest length of the lean vector q, tan(angle_max)."""
        return math.tan(math.radians(self.angle_max_deg))


def _check_step_args(dt, qx, qy, throttle, fx, fy, fz):
    isfinite = math.isfinite
    if not (isinstance(dt, (int, float)) and isfinite(dt) and 0.0 < dt <= 0.1):
        raise ValueError(f'dt = {dt!r} s is out of range: allowed (0, 0.1]')
    if not (isfinite(qx) and isfinite(qy) and isfinite(throttle)):
        raise ValueError(f'command lean = {(qx, qy)!r}, throttle = {throttle!r} is invalid: '
                         'expected finite numbers')
    if not (isfinite(fx) and isfinite(fy) and isfinite(fz)):
        raise ValueError(f'external_force = {(fx, fy, fz)!r} N is invalid: expected 3 finite '
                         'numbers')


class Quadrotor:
    """
    State and one-step integration of the translational dynamics.

    Parameters
    ----------
    params : QuadrotorParams
    position, velocity : (3,) array-like
        Initial state (m, m/s, ENU).
    yaw : float
        Initial heading (rad, ENU).
    hover : bool
        Start with the thrust balancing the weight (True) or at zero thrust.
    pad : LandingPad, optional
        A pad whose top is a surface the vehicle can land on.

    The state is kept in plain floats for speed; :attr:`position`,
    :attr:`velocity` and :attr:`acceleration` return fresh numpy arrays.

    """

    def __init__(self, params: QuadrotorParams | None = None, position=(0.0, 0.0, 0.0),
                 velocity=(0.0, 0.0, 0.0), yaw: float = 0.0, hover: bool = True, pad=None):
        self.params = p = params if params is not None else QuadrotorParams()
        self._p = list(check_finite_vector('position', position))
        self._v = list(check_finite_vector('velocity', velocity))
        self._a = [0.0, 0.0, 0.0]
        self.yaw = float(check_number('yaw', yaw, -1e3, 1e3))
        self._q = [0.0, 0.0]
        self.thrust = p.weight if hover else 0.0
        self.pad = pad
        self.time = 0.0
        self.landed = False
        self.landed_on = None          # 'ground' or 'pad'
        self.touchdown_time = None
        self.touchdown_position = None
        self._pad_offset = None
        self._mass = p.mass
        self._g = p.gravity
        self._lean_max = p.lean_max
        self._thrust_max = p.thrust_max
        self._gains_dt = (None, 0.0, 0.0)  # (dt, lean gain, thrust gain at dt): a cache
        self._top = max(0.0, pad.height) if pad is not None else 0.0   # highest surface (m)
        h = self.surface_height(self._p[0], self._p[1], 0.0)
        if self._p[2] < h - 1e-9:
            raise ValueError(f'position = {tuple(self._p)!r} is invalid: below the surface '
                             f'at height {h:g} m')
        if self._p[2] <= h:
            self._touch_down()   # starts on the ground (or the pad): landed

    # -- read-outs -------------------------------------------------------------------

    @property
    def position(self) -> np.ndarray:
        return np.array(self._p)

    @property
    def velocity(self) -> np.ndarray:
        return np.array(self._v)

    @property
    def acceleration(self) -> np.ndarray:
        """Kinematic acceleration of the last step (m/s^2), gravity included."""
        return np.array(self._a)

    @property
    def lean(self) -> np.ndarray:
        """The lean vector q (2,): tan of the tilt along x and y."""
        return np.array(self._q)

    @property
    def tilt(self) -> float:
        """Angle between the thrust axis and the vertical (rad)."""
        return math.atan(math.hypot(self._q[0], self._q[1]))

    @property
    def cos_tilt(self) -> float:
        return 1.0 / math.sqrt(1.0 + self._q[0] ** 2 + self._q[1] ** 2)

    def attitude_xyzw(self) -> np.ndarray:
        """Attitude quaternion (x, y, z, w) of FLU body in ENU, from lean and yaw."""
        return lean_to_quaternion_xyzw(self._q[0], self._q[1], self.yaw)

    def surface_height(self, x: float, y: float, t: float) -> float:
        """Height of the surface below (x, y) at time t: the pad's top or the ground."""
        pad = self.pad
        if pad is not None and pad.contains(x, y, t):
            return max(0.0, pad.height)
        return 0.0

    # -- dynamics --------------------------------------------------------------------

    def step(self, dt: float, lean_cmd, throttle: float, external_force=(0.0, 0.0, 0.0),
             yaw_cmd: float | None = None) -> None:
        """
        Advance by ``dt`` (s) under a lean vector and throttle command.

        Parameters
        ----------
        dt : float
            Step length (s); the dynamics are integrated exactly over it.
        lean_cmd : (2,) sequence
            Commanded lean vector q (tan of the tilt along x, y); clipped to
            ``tan(angle_max)``.
        throttle : float
            Commanded throttle, clipped to [0, 1]; thrust target ``throttle * T_max``.
        external_force : (3,) sequence
            Disturbance force (N, ENU) over the step.
        yaw_cmd : float, optional
            Heading the vehicle turns to with ``tau_attitude`` (rad).

        """
        qx_c, qy_c = float(lean_cmd[0]), float(lean_cmd[1])
        throttle = float(throttle)
        fx, fy, fz = (float(external_force[0]), float(external_force[1]),
                      float(external_force[2]))
        _check_step_args(dt, qx_c, qy_c, throttle, fx, fy, fz)
        t_new = self.time + dt
        k_att, k_thr = self._response_gains(dt)
        if yaw_cmd is not None and math.isfinite(yaw_cmd):
            self.yaw = wrap_pi(self.yaw + wrap_pi(yaw_cmd - self.yaw) * k_att)
        if self.landed:
            self._step_landed(dt, t_new, throttle, fz)
            return
        # first-order lean and thrust responses, exact for a command held over dt
        norm = math.hypot(qx_c, qy_c)
        if norm > self._lean_max:
            qx_c *= self._lean_max / norm
            qy_c *= self._lean_max / norm
        q = self._q
        q[0] += (qx_c - q[0]) * k_att
        q[1] += (qy_c - q[1]) * k_att
        t_cmd = min(max(throttle, 0.0), 1.0) * self._thrust_max
        self.thrust += (t_cmd - self.thrust) * k_thr
        # thrust along n(q), gravity, the external force
        m = self._mass
        c = self.thrust / math.sqrt(1.0 + q[0] * q[0] + q[1] * q[1]) / m
        a = self._a
        ax = a[0] = c * q[0] + fx / m
        ay = a[1] = c * q[1] + fy / m
        az = a[2] = c + fz / m - self._g
        pos, vel = self._p, self._v
        # exact for a constant acceleration: x += (v_old + v_new) / 2 dt
        v_old = vel[0]
        vel[0] = v_old + ax * dt
        pos[0] += 0.5 * (v_old + vel[0]) * dt
        v_old = vel[1]
        vel[1] = v_old + ay * dt
        pos[1] += 0.5 * (v_old + vel[1]) * dt
        v_old = vel[2]
        vel[2] = v_old + az * dt
        pos[2] += 0.5 * (v_old + vel[2]) * dt
        self.time = t_new
        if pos[2] <= self._top:   # only then can a surface be reached
            h = self.surface_height(pos[0], pos[1], t_new)
            if pos[2] <= h:
                pos[2] = h
                self._touch_down()

    def _response_gains(self, dt: float) -> tuple[float, float]:
        """Return the lean and thrust responses' gains over ``dt`` (1 - exp(-dt / tau))."""
        cached, k_att, k_thr = self._gains_dt
        if dt != cached:
            p = self.params
            k_att = 1.0 - math.exp(-dt / p.tau_attitude)
            k_thr = 1.0 - math.exp(-dt / p.tau_thrust)
            self._gains_dt = (dt, k_att, k_thr)
        return k_att, k_thr

    def _touch_down(self) -> None:
        t = self.time
        pos = self._p
        pad = self.pad
        on_pad = pad is not None and pad.contains(pos[0], pos[1], t)
        self.landed = True
        self.landed_on = 'pad' if on_pad else 'ground'
        self.touchdown_time = t
        self.touchdown_position = np.array(pos)
        if on_pad:
            centre = pad.position(t)
            self._pad_offset = (pos[0] - centre[0], pos[1] - centre[1])
            pv = pad.velocity(t)
            self._v = [float(pv[0]), float(pv[1]), 0.0]
        else:
            self._pad_offset = None
            self._v = [0.0, 0.0, 0.0]
        self._a = [0.0, 0.0, 0.0]
        self._q = [0.0, 0.0]

    def _step_landed(self, dt: float, t_new: float, throttle: float, fz: float) -> None:
        """Stay on the surface (moving with the pad), or lift off if allowed."""
        p = self.params
        t_cmd = min(max(throttle, 0.0), 1.0) * self._thrust_max
        self.thrust += (t_cmd - self.thrust) * (1.0 - math.exp(-dt / p.tau_thrust))
        if not p.latch_on_touchdown and self.thrust + fz > p.weight:
            self.landed = False
            self.landed_on = None
            self._pad_offset = None
            self.time = t_new
            return
        self.time = t_new
        if self._pad_offset is not None:
            centre = self.pad.position(t_new)
            pv = self.pad.velocity(t_new)
            self._p = [centre[0] + self._pad_offset[0], centre[1] + self._pad_offset[1],
                       max(0.0, self.pad.height)]
            self._v = [float(pv[0]), float(pv[1]), 0.0]
        else:
            self._v = [0.0, 0.0, 0.0]
        self._a = [0.0, 0.0, 0.0]


def lean_to_quaternion_xyzw(qx: float, qy: float, yaw: float) -> np.ndarray:
    """
    Quaternion (x, y, z, w) whose body z is along (qx, qy, 1) and heading is ``yaw``.

    The body x axis is the heading direction (cos yaw, sin yaw, 0) made orthogonal
    to the thrust axis; FLU body, ENU world.
    """
    z = np.array([qx, qy, 1.0])
    z /= np.linalg.norm(z)
    h = np.array([math.cos(yaw), math.sin(yaw), 0.0])
    x = h - z * float(h @ z)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    r = np.column_stack([x, y, z])
    trace = r[0, 0] + r[1, 1] + r[2, 2]
    if trace > 0.0:
        w4 = 2.0 * math.sqrt(1.0 + trace)
        q = [(r[2, 1] - r[1, 2]) / w4, (r[0, 2] - r[2, 0]) / w4, (r[1, 0] - r[0, 1]) / w4,
             0.25 * w4]
    else:
        i = int(np.argmax([r[0, 0], r[1, 1], r[2, 2]]))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * math.sqrt(max(1e-12, 1.0 + r[i, i] - r[j, j] - r[k, k]))
        q = [0.0, 0.0, 0.0, (r[k, j] - r[j, k]) / s]
        q[i] = 0.25 * s
        q[j] = (r[j, i] + r[i, j]) / s
        q[k] = (r[k, i] + r[i, k]) / s
    out = np.array(q)
    return out / np.linalg.norm(out)
