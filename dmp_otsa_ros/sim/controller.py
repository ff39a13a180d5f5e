"""
A model of ArduPilot Copter's position controller (AC_PosControl) with default gains.

The paper flew ArduPilot (Section III-C, IV-A, V-A), fed position, velocity and
acceleration setpoints over MAVROS. This module stands in for that low-level
controller in the ROS-free simulator. It is *not* tuned for either planner: every
gain is ArduPilot Copter's default, named after its parameter.

Structure (per axis group, run at the physics rate; ArduPilot runs it at 400 Hz):

Horizontal (x, y together, as AC_PosControl::update_NE_controller)::

    v_t = sqrt_controller(p_t - p; PSC_POSXY_P, WPNAV_ACCEL), |.| <= WPNAV_SPEED
          + v_ff                                       (setpoint velocity)
    a_t = PID(v_t - v; PSC_VELXY_P/I/D, IMAX, FLTE, FLTD) + a_ff   (setpoint accel)
    |a_t| <= g tan(ANGLE_MAX)                          (lean angle limit)
    lean q = a_t / g                                   (accel -> lean angles)

Vertical (as AC_PosControl::update_U_controller)::

    vz_t = sqrt_controller(z_t - z; PSC_POSZ_P, WPNAV_ACCEL_Z),
           clipped to [-WPNAV_SPEED_DN, WPNAV_SPEED_UP], + vz_ff
    az_t = PSC_VELZ_P * lowpass(vz_t - vz; PSC_VELZ_FLTE) + az_ff
    throttle = MOT_THST_HOVER + 0.001 * PID_cm(az_t - az; PSC_ACCZ_P/I, IMAX, FLTE)
    throttle /= cos(tilt)                               (angle boost)

``PID_cm`` works in cm/s^2 and its output is scaled by 0.001 to a throttle
fraction, as ArduPilot's; with hover throttle 0.5 this makes PSC_ACCZ_P = 0.5 a
unit-gain acceleration loop (0.5 * 0.001 * 100 / 0.5 * g ~= 0.98).

Defaults (ArduPilot Copter 4.x, libraries/AC_AttitudeControl/AC_PosControl.cpp
POSCONTROL_* defines for Copter, AC_WPNav.cpp WPNAV_* defines, ANGLE_MAX)::

    PSC_POSXY_P   1.0   1/s        PSC_POSZ_P    1.0   1/s
    PSC_VELXY_P   2.0   1/s        PSC_VELZ_P    5.0   1/s
    PSC_VELXY_I   1.0   1/s^2      PSC_VELZ_FLTE 5 Hz
    PSC_VELXY_D   0.25  -          PSC_ACCZ_P    0.5   (throttle per 1000 cm/s^2 error)
    PSC_VELXY_IMAX 1000 cm/s^2     PSC_ACCZ_I    1.0   (idem, per s)
    PSC_VELXY_FLTE 5 Hz            PSC_ACCZ_IMAX 800   (0.8 throttle)
    PSC_VELXY_FLTD 5 Hz            PSC_ACCZ_FLTE 20 Hz
    ANGLE_MAX     3000 cdeg (30 deg)
    WPNAV_SPEED   1000 cm/s, WPNAV_ACCEL 250 cm/s^2 (horizontal correction limits)
    WPNAV_SPEED_UP 250 cm/s, WPNAV_SPEED_DN 150 cm/s, WPNAV_ACCEL_Z 100 cm/s^2

Simplifications, stated: the jerk-limited input shaping of Guided mode is left
out (the DMP setpoint is already smooth; ArduPilot's shaper then follows it
closely), the setpoint is propagated between updates with its own velocity and
acceleration as Guided mode does, the acceleration used by the vertical loop is
the true one of the last physics step (a perfect IMU), and the attitude loops are
the first-order lean response of :mod:`.quadrotor`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

from ..core.params import check_finite_vector, check_number
from .quadrotor import QuadrotorParams

__all__ = ['ArduCopterGains', 'GAIN_SOURCES', 'PositionController', 'sqrt_controller']


@dataclass(frozen=True)
class ArduCopterGains:
    """ArduPilot Copter position controller gains and limits, SI units (defaults)."""

    pos_xy_p: float = 1.0          # 1/s       PSC_POSXY_P
    vel_xy_p: float = 2.0          # 1/s       PSC_VELXY_P
    vel_xy_i: float = 1.0          # 1/s^2     PSC_VELXY_I
    vel_xy_d: float = 0.25         # -         PSC_VELXY_D
    vel_xy_imax: float = 10.0      # m/s^2     PSC_VELXY_IMAX (1000 cm/s^2)
    vel_xy_filt_hz: float = 5.0    # Hz        PSC_VELXY_FLTE
    vel_xy_filt_d_hz: float = 5.0  # Hz        PSC_VELXY_FLTD
    pos_z_p: float = 1.0           # 1/s       PSC_POSZ_P
    vel_z_p: float = 5.0           # 1/s       PSC_VELZ_P
    vel_z_filt_hz: float = 5.0     # Hz        PSC_VELZ_FLTE
    acc_z_p: float = 0.5           # 1/(1000 cm/s^2)    PSC_ACCZ_P
    acc_z_i: float = 1.0           # 1/(1000 cm/s^2 s)  PSC_ACCZ_I
    acc_z_imax: float = 0.8        # throttle  PSC_ACCZ_IMAX (800)
    acc_z_filt_hz: float = 20.0    # Hz        PSC_ACCZ_FLTE
    angle_max_deg: float = 30.0    # deg       ANGLE_MAX (3000 cdeg)
    speed_xy: float = 10.0         # m/s       WPNAV_SPEED (1000 cm/s)
    accel_xy: float = 2.5          # m/s^2     WPNAV_ACCEL (250 cm/s^2)
    speed_up: float = 2.5          # m/s       WPNAV_SPEED_UP (250 cm/s)
    speed_down: float = 1.5        # m/s       WPNAV_SPEED_DN (150 cm/s)
    accel_z: float = 1.0           # m/s^2     WPNAV_ACCEL_Z (100 cm/s^2)

    def __post_init__(self):
        for f in fields(self):
            check_number(f.name, getattr(self, f.name), 0.0, 1000.0)
        check_number('angle_max_deg', self.angle_max_deg, 1.0, 80.0)


#: ArduPilot parameter (and source) behind every gain, for docs/simulation.md.
GAIN_SOURCES = {
    'pos_xy_p': 'PSC_POSXY_P', 'vel_xy_p': 'PSC_VELXY_P', 'vel_xy_i': 'PSC_VELXY_I',
    'vel_xy_d': 'PSC_VELXY_D', 'vel_xy_imax': 'PSC_VELXY_IMAX',
    'vel_xy_filt_hz': 'PSC_VELXY_FLTE', 'vel_xy_filt_d_hz': 'PSC_VELXY_FLTD',
    'pos_z_p': 'PSC_POSZ_P', 'vel_z_p': 'PSC_VELZ_P', 'vel_z_filt_hz': 'PSC_VELZ_FLTE',
    'acc_z_p': 'PSC_ACCZ_P', 'acc_z_i': 'PSC_ACCZ_I', 'acc_z_imax': 'PSC_ACCZ_IMAX',
    'acc_z_filt_hz': 'PSC_ACCZ_FLTE', 'angle_max_deg': 'ANGLE_MAX',
    'speed_xy': 'WPNAV_SPEED', 'accel_xy': 'WPNAV_ACCEL', 'speed_up': 'WPNAV_SPEED_UP',
    'speed_down': 'WPNAV_SPEED_DN', 'accel_z': 'WPNAV_ACCEL_Z',
}


def sqrt_controller(error: float, p: float, accel_limit: float, dt: float) -> float:
    """
    Square-root controller of ArduPilot: P near zero, constant deceleration far out.

    Returns the correction (velocity for a position error): ``p * error`` while
    ``|error| <= accel_limit / p^2``, else ``sqrt(2 accel_limit (|error| - d/2))``
    with ``d = accel_limit / p^2`` (continuous and with a continuous slope there),
    and never more than would remove the error within one step ``dt``.
    """
    if accel_limit <= 0.0:
        out = p * error
    elif p == 0.0:
        out = math.copysign(math.sqrt(2.0 * accel_limit * abs(error)), error)
    else:
        linear = accel_limit / (p * p)
        if abs(error) > linear:
            out = math.copysign(math.sqrt(2.0 * accel_limit * (abs(error) - 0.5 * linear)),
                                error)
        else:
            out = p * error
    if dt > 0.0 and abs(out) > abs(error) / dt:
        out = error / dt
    return out


def _alpha(dt: float, hz: float) -> float:
    """Coefficient of ArduPilot's first-order low-pass filter (1 when ``hz`` is 0)."""
    if hz <= 0.0:
        return 1.0
    rc = 1.0 / (2.0 * math.pi * hz)
    return dt / (dt + rc)


class PositionController:
    """
    Position -> velocity -> acceleration cascade of ArduPilot Copter (see module doc).

    Parameters
    ----------
    gains : ArduCopterGains, optional
        ArduPilot defaults when omitted.
    vehicle : QuadrotorParams, optional
        Gives gravity and the hover throttle (MOT_THST_HOVER = 1 / thrust-to-weight).

    Call :meth:`set_target` whenever a setpoint arrives and :meth:`update` every
    control step; :meth:`update` returns ``(lean_x, lean_y, throttle)`` for
    :meth:`Quadrotor.step <dmp_otsa_ros.sim.quadrotor.Quadrotor.step>`.

    """

    def __init__(self, gains: ArduCopterGains | None = None,
                 vehicle: QuadrotorParams | None = None):
        self.gains = gains if gains is not None else ArduCopterGains()
        self.vehicle = vehicle if vehicle is not None else QuadrotorParams()
        self._g = self.vehicle.gravity
        self._hover = self.vehicle.hover_throttle
        self._accel_max_xy = self._g * math.tan(math.radians(self.gains.angle_max_deg))
        self._imax_z = max(self.gains.acc_z_imax, self._hover)  # ArduPilot raises IMAX so
        self.target_position = [0.0, 0.0, 0.0]                   # the I term can hover
        self.target_velocity = [0.0, 0.0, 0.0]
        self.target_acceleration = [0.0, 0.0, 0.0]
        self.target_yaw = None
        self._alphas = (None, ())      # (dt, filter coefficients at dt): a cache
        self.reset()

    def reset(self) -> None:
        """Clear integrators and filters (next update starts them from its inputs)."""
        self._ixy = [0.0, 0.0]
        self._efxy = [0.0, 0.0]
        self._dxy = [0.0, 0.0]
        self._limit_xy = (0.0, 0.0)
        self._efz = 0.0
        self._eaz = 0.0
        self._iz = 0.0
        self._thr_upper = self._thr_lower = False
        self._fresh = True
        self.velocity_target = [0.0, 0.0, 0.0]
        self.accel_target = [0.0, 0.0, 0.0]
        self.throttle = self._hover

    def set_target(self, position, velocity=(0.0, 0.0, 0.0), acceleration=(0.0, 0.0, 0.0),
                   yaw: float | None = None) -> None:
        """Take a new position/velocity/acceleration setpoint (ENU, SI), as Guided mode does."""
        self.target_position = list(check_finite_vector('setpoint position', position))
        self.target_velocity = list(check_finite_vector('setpoint velocity', velocity))
        self.target_acceleration = list(check_finite_vector('setpoint acceleration',
                                                            acceleration))
        if yaw is not None:
            check_number('setpoint yaw', yaw, -1e3, 1e3)
        self.target_yaw = yaw

    def update(self, dt: float, position, velocity, accel_z: float,
               cos_tilt: float = 1.0) -> tuple[float, float, float]:
        """
        One control step.

        Parameters
        ----------
        dt : float
            Step (s).
        position, velocity : (3,) sequence
            Vehicle state (m, m/s).
        accel_z : float
            Measured vertical acceleration (m/s^2, gravity removed, up positive).
        cos_tilt : float
            Cosine of the current tilt, for the angle boost.

        Returns
        -------
        (lean_x, lean_y, throttle) : tuple of float

        """
        gn = self.gains
        px, py, pz = position[0], position[1], position[2]
        vx, vy, vz = velocity[0], velocity[1], velocity[2]
        tp, tv, ta = self.target_position, self.target_velocity, self.target_acceleration
        fresh = self._fresh
        self._fresh = False

        # -- horizontal: position P (sqrt) -> velocity PID -> acceleration -> lean
        ex, ey = tp[0] - px, tp[1] - py
        e = math.hypot(ex, ey)
        if e > 0.0:
            c = sqrt_controller(e, gn.pos_xy_p, gn.accel_xy, dt)
            c = min(c, gn.speed_xy) / e
            cx, cy = ex * c, ey * c
        else:
            cx = cy = 0.0
        vtx, vty = cx + tv[0], cy + tv[1]
        efx, efy = self._efxy
        a_e, a_d, a_vz, a_az = self._filter_alphas(dt)
        if fresh:
            efx, efy = vtx - vx, vty - vy
            dx = dy = 0.0
        else:
            nfx = efx + ((vtx - vx) - efx) * a_e
            nfy = efy + ((vty - vy) - efy) * a_e
            dx = self._dxy[0] + ((nfx - efx) / dt - self._dxy[0]) * a_d
            dy = self._dxy[1] + ((nfy - efy) / dt - self._dxy[1]) * a_d
            efx, efy = nfx, nfy
        self._efxy = [efx, efy]
        self._dxy = [dx, dy]
        ix, iy = self._ixy
        dix, diy = gn.vel_xy_i * efx * dt, gn.vel_xy_i * efy * dt
        old_len = math.hypot(ix, iy)
        ix, iy = ix + dix, iy + diy
        lx, ly = self._limit_xy
        new_len = math.hypot(ix, iy)
        if dix * lx + diy * ly > 0.0 and new_len > old_len:   # no wind-up into the limit
            ix, iy = ix * old_len / new_len, iy * old_len / new_len
            new_len = old_len
        if new_len > gn.vel_xy_imax:
            ix, iy = ix * gn.vel_xy_imax / new_len, iy * gn.vel_xy_imax / new_len
        self._ixy = [ix, iy]
        ax = gn.vel_xy_p * efx + ix + gn.vel_xy_d * dx + ta[0]
        ay = gn.vel_xy_p * efy + iy + gn.vel_xy_d * dy + ta[1]
        a_len = math.hypot(ax, ay)
        if a_len > self._accel_max_xy:
            self._limit_xy = (ax, ay)
            ax, ay = ax * self._accel_max_xy / a_len, ay * self._accel_max_xy / a_len
        else:
            self._limit_xy = (0.0, 0.0)

        # -- vertical: position P (sqrt) -> velocity P -> acceleration PI -> throttle
        cz = sqrt_controller(tp[2] - pz, gn.pos_z_p, gn.accel_z, dt)
        cz = min(max(cz, -gn.speed_down), gn.speed_up)
        vtz = cz + tv[2]
        if fresh:
            self._efz = vtz - vz
        else:
            self._efz += ((vtz - vz) - self._efz) * a_vz
        az = gn.vel_z_p * self._efz + ta[2]
        ea_raw = az - accel_z
        if fresh:
            self._eaz = ea_raw
        else:
            self._eaz += (ea_raw - self._eaz) * a_az
        ea = self._eaz * 100.0                 # cm/s^2, ArduPilot's PID units
        limited = self._thr_upper or self._thr_lower
        if not limited or (self._iz > 0.0 > ea) or (self._iz < 0.0 < ea):
            self._iz += gn.acc_z_i * ea * dt * 0.001
            self._iz = min(max(self._iz, -self._imax_z), self._imax_z)
        thr = self._hover + gn.acc_z_p * ea * 0.001 + self._iz
        thr /= max(cos_tilt, 0.1)              # angle boost
        self._thr_upper = thr > 1.0
        self._thr_lower = thr < 0.0
        thr = min(max(thr, 0.0), 1.0)

        self.velocity_target = [vtx, vty, vtz]
        self.accel_target = [ax, ay, az]
        self.throttle = thr
        # Guided mode propagates the setpoint with its own velocity and acceleration
        tp[0] += (tv[0] + 0.5 * ta[0] * dt) * dt
        tp[1] += (tv[1] + 0.5 * ta[1] * dt) * dt
        tp[2] += (tv[2] + 0.5 * ta[2] * dt) * dt
        tv[0] += ta[0] * dt
        tv[1] += ta[1] * dt
        tv[2] += ta[2] * dt
        return ax / self._g, ay / self._g, thr

    def _filter_alphas(self, dt: float) -> tuple:
        """Return the low-pass coefficients at ``dt``: velocity xy error, D, z, accel z."""
        cached_dt, alphas = self._alphas
        if dt != cached_dt:
            gn = self.gains
            alphas = (_alpha(dt, gn.vel_xy_filt_hz), _alpha(dt, gn.vel_xy_filt_d_hz),
                      _alpha(dt, gn.vel_z_filt_hz), _alpha(dt, gn.acc_z_filt_hz))
            self._alphas = (dt, alphas)
        return alphas
