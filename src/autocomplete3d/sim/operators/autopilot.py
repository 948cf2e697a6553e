"""Autopilot-like operators: orbit setpoints as flight stacks generate them.

Two styles, written from the documented behaviour of the flight modes (not their code):

* ``px4_orbit`` (PX4's Orbit flight task): the velocity setpoint is the tangential speed
  (``speed_mps``) along the orbit plus a radial P correction towards the orbit
  (``radial_gain``, also on the height); the nose points at the centre; the setpoint is
  slewed within an acceleration limit that itself ramps up at a jerk limit.
* ``ardupilot_circle`` (ArduPilot's Circle mode): a target point moves round the orbit at an
  angular rate (``rate_degps``), ramped up with an angular acceleration of ``accel_mps2 /
  radius``; the position controller follows it with the target's velocity as feed-forward
  and a square-root controller on the position error (linear near the target, acceleration
  limited far from it); the nose points at the centre.

Both fly whatever path the task is: a climbing or descending helix round a cylinder, a cone
whose radius follows the height, or the rounded rectangle of a box at constant standoff.
The approach legs are flown as a mission would: take off at ``climb_speed_mps``, hold
position for a hover, and go to the next point at ``transit_speed_mps`` slowing down with the
acceleration limit, nose along the path. The state estimate errs by a slowly wandering
offset (``estimate_error_m``), the only randomness.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields
from enum import StrEnum

import numpy as np

from autocomplete3d.sim.operators.approach import LegKind, Mission, Phase, wrap_mod
from autocomplete3d.sim.operators.base import Operator
from autocomplete3d.sim.vehicle import Command, VehicleState

__all__ = ["AutopilotStyle", "AutopilotParams", "AutopilotOperator"]


class AutopilotStyle(StrEnum):
    PX4_ORBIT = "px4_orbit"
    ARDUPILOT_CIRCLE = "ardupilot_circle"


@dataclass(frozen=True)
class AutopilotParams:
    """An orbit-flying autopilot (SI units).

    Parameters
    ----------
    style : px4_orbit or ardupilot_circle.
    speed_mps : tangential speed of a px4_orbit, m/s.
    rate_degps : angular rate of an ardupilot_circle, deg/s (capped so that the speed stays
        below the vehicle's limit).
    radial_gain : px4_orbit: radial and vertical P gain; ardupilot_circle: position P gain,
        1/s.
    accel_mps2 : acceleration limit of the setpoint smoothing, m/s^2.
    jerk_mps3 : jerk limit of a px4_orbit's smoothing, m/s^3.
    yaw_gain : yaw rate per rad of heading error, 1/s.
    transit_speed_mps, climb_speed_mps : mission speeds of the approach, m/s.
    arrive_m : acceptance radius of an approach leg, m.
    setpoint_rate_hz : how often a setpoint is sent, Hz.
    estimate_error_m : standard deviation of the wandering position-estimate error, m.
    """

    style: AutopilotStyle = AutopilotStyle.PX4_ORBIT
    speed_mps: float = 1.0
    rate_degps: float = 12.0
    radial_gain: float = 1.0
    accel_mps2: float = 1.5
    jerk_mps3: float = 4.0
    yaw_gain: float = 2.0
    transit_speed_mps: float = 1.5
    climb_speed_mps: float = 0.5
    arrive_m: float = 0.25
    setpoint_rate_hz: float = 50.0
    estimate_error_m: float = 0.03

    def __post_init__(self) -> None:
        object.__setattr__(self, "style", AutopilotStyle(self.style))
        for f in fields(self):
            if f.name == "style":
                continue
            v = getattr(self, f.name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0.0):
                raise ValueError(f"{f.name} must be a finite number >= 0, got {v!r}")
            if f.name != "estimate_error_m" and v <= 0.0:
                raise ValueError(f"{f.name} must be > 0, got {v!r}")

    @property
    def control_rate_hz(self) -> float:
        return self.setpoint_rate_hz

    @staticmethod
    def random(rng: np.random.Generator | int, style: AutopilotStyle | str | None = None
               ) -> AutopilotParams:
        """An autopilot configured as users do: 0.5-1.8 m/s or 6-20 deg/s, gains and
        limits round the stacks' defaults, 20-50 Hz setpoints."""
        gen = np.random.default_rng(rng)
        st = (AutopilotStyle.PX4_ORBIT if gen.uniform() < 0.5
              else AutopilotStyle.ARDUPILOT_CIRCLE) if style is None else AutopilotStyle(style)
        return AutopilotParams(
            style=st,
            speed_mps=float(gen.uniform(0.5, 1.8)),
            rate_degps=float(gen.uniform(6.0, 20.0)),
            radial_gain=float(gen.uniform(0.5, 1.5)),
            accel_mps2=float(gen.uniform(0.5, 3.0)),
            jerk_mps3=float(gen.uniform(2.0, 8.0)),
            yaw_gain=float(gen.uniform(1.0, 3.0)),
            transit_speed_mps=float(gen.uniform(0.8, 2.0)),
            climb_speed_mps=float(gen.uniform(0.3, 0.5)),
            arrive_m=float(gen.uniform(0.15, 0.4)),
            setpoint_rate_hz=float(gen.choice([20.0, 25.0, 50.0])),
            estimate_error_m=float(gen.uniform(0.0, 0.08)),
        )

    def to_dict(self) -> dict:
        d = asdict(self)
        d["style"] = self.style.value
        return d

    @staticmethod
    def from_dict(d: dict) -> AutopilotParams:
        names = {f.name for f in fields(AutopilotParams)}
        unknown = set(d) - names
        if unknown:
            raise ValueError(f"unknown autopilot parameter(s): {', '.join(sorted(unknown))}")
        return AutopilotParams(**d)


def _sqrt_controller(e: np.ndarray, k: float, a: float) -> np.ndarray:
    """Velocity (3,) towards error ``e``: ``k e`` near it, ``sqrt(2 a (|e| - a / 2k^2))``
    beyond ``a / k^2`` (the braking distance at acceleration ``a``)."""
    n = float(np.linalg.norm(e))
    lin = a / (k * k)
    if n <= lin or n < 1e-9:
        return k * e
    return e / n * math.sqrt(2.0 * a * (n - 0.5 * lin))


class AutopilotOperator(Operator):
    """A streaming autopilot: one :meth:`step` per setpoint (see :class:`.Operator` for the
    parameters; ``params`` an :class:`AutopilotParams`, setpoints clipped to
    ``vehicle_params``' limits, ``seed`` that of the estimate error)."""

    params_type = AutopilotParams
    params: AutopilotParams

    @property
    def control_rate_hz(self) -> float:
        return self.params.setpoint_rate_hz

    def reset(self) -> None:
        self._rng = np.random.default_rng(self.seed)
        self.mission = Mission(self.task, self.approach, self.params.arrive_m)
        self._t_last: float | None = None
        self._est = np.zeros(3)
        self._v_sp: np.ndarray | None = None
        self._a_sp = np.zeros(3)
        self._psi: float | None = None
        self._psi_rate = 0.0
        self._hold: np.ndarray | None = None

    def _orbit_velocity(self, p: np.ndarray, dt: float) -> np.ndarray:
        pp, m = self.params, self.mission
        phi = max(m.phi or 0.0, 0.0)
        vmax = 0.95 * self.vehicle_params.max_horizontal_speed_mps
        if pp.style is AutopilotStyle.PX4_ORBIT:
            target = m.orbit_point(phi)
            return min(pp.speed_mps, vmax) * m.orbit_tangent(phi) + pp.radial_gain * (target - p)
        # ArduPilot Circle: a target point moving at a ramped angular rate.
        if self._psi is None:
            self._psi, self._psi_rate = phi, 0.0
        mpr = max(m.metres_per_rad, 0.1)
        omega = min(math.radians(pp.rate_degps), vmax / mpr)
        alpha = pp.accel_mps2 / mpr
        self._psi_rate = min(omega, self._psi_rate + alpha * dt)
        self._psi = min(self._psi + self._psi_rate * dt, self.task.total_angle_rad + 0.05)
        a = m.orbit_point(self._psi - 1e-3)
        b = m.orbit_point(self._psi + 1e-3)
        v_target = (b - a) / 2e-3 * self._psi_rate
        e = 0.5 * (a + b) - p
        return v_target + _sqrt_controller(e, pp.radial_gain, pp.accel_mps2)

    def _leg_velocity(self, ref, p: np.ndarray) -> np.ndarray:
        pp = self.params
        e = ref.target - p
        if ref.leg is LegKind.HOVER:
            if self._hold is None:
                self._hold = ref.target.copy()
            return _sqrt_controller(self._hold - p, pp.radial_gain, pp.accel_mps2)
        self._hold = None
        if ref.leg is LegKind.CLIMB:
            speed = min(pp.climb_speed_mps, math.sqrt(2.0 * 0.5 * ref.remaining_m))
        else:
            speed = min(pp.transit_speed_mps,
                        math.sqrt(2.0 * pp.accel_mps2 * 0.5 * ref.remaining_m) + 0.2)
        return speed * ref.direction + pp.radial_gain * e

    def _smooth(self, v_sp: np.ndarray, v_now: np.ndarray, dt: float) -> np.ndarray:
        """The setpoint moved towards ``v_sp`` within the acceleration (and, for PX4, jerk)
        limits."""
        pp = self.params
        if self._v_sp is None:
            self._v_sp = v_now.copy()
        dv = v_sp - self._v_sp
        n = float(np.linalg.norm(dv))
        if pp.style is AutopilotStyle.PX4_ORBIT:
            # The acceleration limit itself ramps up at the jerk limit (and drops at once).
            lim = min(pp.accel_mps2, float(np.linalg.norm(self._a_sp)) + pp.jerk_mps3 * dt)
        else:
            lim = pp.accel_mps2
        step = dv if n <= lim * dt else dv * (lim * dt / n)
        self._a_sp = step / dt
        self._v_sp = self._v_sp + step
        return self._v_sp

    def step(self, t: float, state: VehicleState) -> Command:
        """The setpoint sent at ``t`` s for the vehicle's ``state``."""
        t, dt = self._tick(t, state)
        pp = self.params
        b = math.exp(-dt / 5.0)
        self._est = b * self._est + math.sqrt(1.0 - b * b) * pp.estimate_error_m \
            * self._rng.standard_normal(3)
        p = state.position + self._est
        ref = self.mission.update(t, p)
        if ref.phase is Phase.DONE:
            return Command.hover()
        if ref.phase is Phase.ORBIT:
            v_sp = self._orbit_velocity(p, dt)
        else:
            v_sp = self._leg_velocity(ref, p)
        vp = self.vehicle_params
        h = math.hypot(v_sp[0], v_sp[1])
        if h > vp.max_horizontal_speed_mps:
            v_sp[:2] *= vp.max_horizontal_speed_mps / h
        v_sp[2] = min(max(v_sp[2], -vp.max_vertical_speed_mps), vp.max_vertical_speed_mps)
        v = self._smooth(v_sp, np.asarray(state.velocity, dtype=float), dt).copy()
        h = math.hypot(v[0], v[1])
        if h > vp.max_horizontal_speed_mps:
            v[:2] *= vp.max_horizontal_speed_mps / h
        v[2] = min(max(v[2], -vp.max_vertical_speed_mps), vp.max_vertical_speed_mps)
        yaw = float(state.yaw)
        if ref.phase is Phase.ORBIT or ref.leg is not LegKind.TRANSIT:
            prim = self.task.primitive
            foot = prim.base_center + float(np.dot(p - prim.base_center, prim.axis)) * prim.axis
            goal = math.atan2(foot[1] - p[1], foot[0] - p[0])
        else:
            goal = math.atan2(v[1], v[0]) if math.hypot(v[0], v[1]) > 0.3 else yaw
        r = min(max(pp.yaw_gain * wrap_mod(goal - yaw), -vp.max_yaw_rate_radps),
                vp.max_yaw_rate_radps)
        c, s = math.cos(yaw), math.sin(yaw)
        return Command(vx=float(c * v[0] + s * v[1]), vy=float(-s * v[0] + c * v[1]),
                       vz=float(v[2]), yaw_rate=float(r))
