"""The vehicle interface: what any backend (the simulator, a ROS-connected drone) provides.

The online pipeline stands on this module and never on a backend: it reads a
:class:`VehicleState` (time, position, velocity, heading), sends a :class:`Command` (a
body-frame ``cmd_vel``, as on the AR.Drone and MAVROS's body velocity setpoints) and plans
within the :class:`VehicleParams` (speed and yaw-rate limits, the velocity loop's response
lag, the airframe radius). A control loop needs from a vehicle what :class:`Backend` names;
a simulated one also lets time pass (:class:`SimulatedBackend`).

Frames: world ENU (z up); body x forward, y left, z up, rotated from the world by ``yaw``
only (REP-103).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from autocomplete3d.geometry.frames import check_vector3, wrap_angle

__all__ = [
    "GRAVITY_MPS2",
    "VehicleParams",
    "TUM_SIMULATOR",
    "ARDRONE2",
    "PRESETS",
    "Command",
    "VehicleState",
    "world_from_body",
    "body_from_world",
    "command_from_world_velocity",
    "Backend",
    "SimulatedBackend",
]

#: Standard gravity, m/s^2.
GRAVITY_MPS2 = 9.81


def _check_finite(name: str, value: float) -> float:
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return value


def _check_positive(name: str, value: float) -> float:
    value = _check_finite(name, value)
    if value <= 0.0:
        raise ValueError(f"{name} must be > 0, got {value!r}")
    return value


def _read_only_vector3(name: str, value) -> np.ndarray:
    """``value`` as a read-only finite float copy of shape (3,)."""
    arr = check_vector3(value, name)
    arr.flags.writeable = False
    return arr


@dataclass(frozen=True)
class VehicleParams:
    """Limits and response of a velocity-controlled multirotor (SI units, named in fields).

    Parameters
    ----------
    name : preset name.
    max_horizontal_speed_mps : limit on the norm of the horizontal command, m/s.
    max_vertical_speed_mps : limit on the vertical command, m/s.
    max_yaw_rate_radps : limit on the yaw-rate command, rad/s.
    max_tilt_rad : maximum roll/pitch, rad; limits horizontal acceleration to g tan(tilt).
    horizontal_time_constant_s : lag of the velocity loop, s (alone, 95 % in 3 tau).
    vertical_time_constant_s : first-order lag of vertical velocity, s.
    yaw_time_constant_s : first-order lag of yaw rate, s.
    drag_per_s : linear drag coefficient per unit mass, 1/s (acceleration = -k * airspeed).
    radius_m : collision radius of the airframe, m.
    camera_hfov_deg, camera_vfov_deg : front camera field of view, degrees.
    max_landing_speed_mps : fastest downward speed at ground contact that is not a crash, m/s.
    tilt_time_constant_s : lag of the attitude (tilt, hence horizontal thrust), s.
    """

    name: str
    max_horizontal_speed_mps: float
    max_vertical_speed_mps: float
    max_yaw_rate_radps: float
    max_tilt_rad: float
    horizontal_time_constant_s: float
    vertical_time_constant_s: float
    yaw_time_constant_s: float
    drag_per_s: float
    radius_m: float
    camera_hfov_deg: float = 73.5
    camera_vfov_deg: float = 58.5
    max_landing_speed_mps: float = 1.0
    tilt_time_constant_s: float = 0.1

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise ValueError(f"name must be a non-empty string, got {self.name!r}")
        for f in (
            "max_horizontal_speed_mps",
            "max_vertical_speed_mps",
            "max_yaw_rate_radps",
            "horizontal_time_constant_s",
            "vertical_time_constant_s",
            "yaw_time_constant_s",
            "radius_m",
            "max_landing_speed_mps",
            "tilt_time_constant_s",
        ):
            object.__setattr__(self, f, _check_positive(f, getattr(self, f)))
        tilt = _check_positive("max_tilt_rad", self.max_tilt_rad)
        if tilt >= math.pi / 2:
            raise ValueError(f"max_tilt_rad must be < pi/2, got {tilt!r}")
        object.__setattr__(self, "max_tilt_rad", tilt)
        drag = _check_finite("drag_per_s", self.drag_per_s)
        if drag < 0.0:
            raise ValueError(f"drag_per_s must be >= 0, got {drag!r}")
        object.__setattr__(self, "drag_per_s", drag)
        for f in ("camera_hfov_deg", "camera_vfov_deg"):
            fov = _check_positive(f, getattr(self, f))
            if fov >= 180.0:
                raise ValueError(f"{f} must be < 180 degrees, got {fov!r}")
            object.__setattr__(self, f, fov)

    @property
    def max_horizontal_accel_mps2(self) -> float:
        """Largest horizontal thrust acceleration the tilt limit allows, m/s^2."""
        return GRAVITY_MPS2 * math.tan(self.max_tilt_rad)

    def command_limits(self) -> np.ndarray:
        """(4,) largest command on each axis (vx, vy, vz m/s, yaw rate rad/s): what a full
        stick deflection asks for."""
        return np.array([self.max_horizontal_speed_mps, self.max_horizontal_speed_mps,
                         self.max_vertical_speed_mps, self.max_yaw_rate_radps])


#: The Gazebo ``tum_simulator`` AR.Drone the thesis flew (its cmd_vel limits); its simulated
#: velocity controller answers faster than the real drone.
TUM_SIMULATOR = VehicleParams(
    name="tum_simulator",
    max_horizontal_speed_mps=2.0,
    max_vertical_speed_mps=0.5,
    max_yaw_rate_radps=1.5,
    max_tilt_rad=0.5,
    horizontal_time_constant_s=0.25,
    vertical_time_constant_s=0.2,
    yaw_time_constant_s=0.1,
    drag_per_s=0.5,
    radius_m=0.3,
    tilt_time_constant_s=0.05,
)

#: The real AR.Drone 2.0 with its default firmware limits: 12 deg tilt, 0.7 m/s climb,
#: 100 deg/s yaw; a 0 -> 1 m/s step reaches 95 % in 1.7 s (``horizontal_time_constant_s``
#: was solved for that with the 0.1 s tilt lag and the drag below). The 2 m/s command ceiling
#: is our choice (as in the simulator), well under the 12 deg terminal speed of ~4.6 m/s.
ARDRONE2 = VehicleParams(
    name="ardrone2",
    max_horizontal_speed_mps=2.0,
    max_vertical_speed_mps=0.7,
    max_yaw_rate_radps=math.radians(100.0),
    max_tilt_rad=math.radians(12.0),
    horizontal_time_constant_s=0.6127,
    vertical_time_constant_s=0.3,
    yaw_time_constant_s=0.2,
    drag_per_s=0.45,
    radius_m=0.3,
    tilt_time_constant_s=0.1,
)

PRESETS: dict[str, VehicleParams] = {p.name: p for p in (TUM_SIMULATOR, ARDRONE2)}


@dataclass(frozen=True)
class Command:
    """A ``cmd_vel``: velocity in the BODY frame (x forward, y left, z up), m/s, and yaw rate,
    rad/s (anticlockwise seen from above)."""

    vx: float = 0.0
    vy: float = 0.0
    vz: float = 0.0
    yaw_rate: float = 0.0

    def __post_init__(self) -> None:
        for f in ("vx", "vy", "vz", "yaw_rate"):
            object.__setattr__(self, f, _check_finite(f"command {f}", getattr(self, f)))

    @staticmethod
    def hover() -> Command:
        """The zero command: hold position."""
        return Command()

    def as_array(self) -> np.ndarray:
        """``(4,)`` array ``[vx, vy, vz, yaw_rate]`` (m/s, m/s, m/s, rad/s)."""
        return np.array([self.vx, self.vy, self.vz, self.yaw_rate], dtype=float)


@dataclass(frozen=True, eq=False)
class VehicleState:
    """State of the vehicle at time ``t``: what the pipeline reads from any backend.

    Parameters
    ----------
    t : time, s (the backend's: sim time, or a message's header stamp).
    position : (3,) airframe centre in the world, m.
    velocity : (3,) world velocity, m/s.
    yaw : heading of body x from world x, anticlockwise, rad, wrapped to [-pi, pi).
    yaw_rate : rad/s.

    Arrays are stored as read-only copies; equality is identity (compare fields with NumPy).
    A backend may extend it with what only it knows (the simulator's
    :class:`~autocomplete3d.sim.vehicle.SimState`).
    """

    t: float
    position: np.ndarray
    velocity: np.ndarray
    yaw: float
    yaw_rate: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "t", _check_finite("t", self.t))
        object.__setattr__(self, "position", _read_only_vector3("position", self.position))
        object.__setattr__(self, "velocity", _read_only_vector3("velocity", self.velocity))
        object.__setattr__(self, "yaw", wrap_angle(_check_finite("yaw", self.yaw)))
        object.__setattr__(self, "yaw_rate", _check_finite("yaw_rate", self.yaw_rate))


def world_from_body(v_body, yaw) -> np.ndarray:
    """Rotate body-frame vectors to the world frame by the yaw angle.

    Parameters
    ----------
    v_body : (..., 3) vectors in the body frame (e.g. m/s).
    yaw : rad, a scalar or an array broadcasting against ``v_body[..., 0]``.

    Returns
    -------
    (..., 3) the same vectors in the world frame.
    """
    v = np.asarray(v_body, dtype=float)
    if v.ndim == 0 or v.shape[-1] != 3:
        raise ValueError(f"v_body must have shape (..., 3), got {v.shape}")
    yaw = np.asarray(yaw, dtype=float)
    if not np.all(np.isfinite(yaw)):
        raise ValueError("yaw must be finite")
    c, s = np.cos(yaw), np.sin(yaw)
    try:
        out = np.stack(
            np.broadcast_arrays(c * v[..., 0] - s * v[..., 1], s * v[..., 0] + c * v[..., 1],
                                v[..., 2] + 0.0 * yaw),
            axis=-1,
        )
    except ValueError:
        raise ValueError(
            f"yaw of shape {yaw.shape} does not broadcast against vectors of shape {v.shape}"
        ) from None
    return out


def body_from_world(v_world, yaw) -> np.ndarray:
    """Rotate world-frame vectors to the body frame by the yaw angle (inverse of
    :func:`world_from_body`); ``v_world`` is (..., 3), ``yaw`` in rad."""
    return world_from_body(v_world, -np.asarray(yaw, dtype=float))


def command_from_world_velocity(v_world, yaw: float, yaw_rate: float = 0.0) -> Command:
    """The :class:`Command` that asks for world velocity ``v_world`` (3,) m/s at heading
    ``yaw`` rad, with ``yaw_rate`` rad/s. Not clipped to any vehicle's limits."""
    v = np.asarray(v_world, dtype=float)
    if v.shape != (3,):
        raise ValueError(f"v_world must have shape (3,), got {v.shape}")
    b = body_from_world(v, float(yaw))
    return Command(vx=float(b[0]), vy=float(b[1]), vz=float(b[2]), yaw_rate=float(yaw_rate))


@runtime_checkable
class Backend(Protocol):
    """What a control loop needs from a vehicle.

    ``params`` are its limits and response; :meth:`state` is its latest state (its ``t`` is
    the backend's time: nothing above it reads a clock); :meth:`send` commands it, and the
    vehicle flies that command until the next one (or its own failsafe).
    """

    params: VehicleParams

    def state(self) -> VehicleState:
        """The vehicle's latest state."""
        ...

    def send(self, command: Command) -> None:
        """Fly ``command`` from now on."""
        ...


@runtime_checkable
class SimulatedBackend(Backend, Protocol):
    """A :class:`Backend` whose time passes only when told: a simulator."""

    def advance(self, duration_s: float) -> None:
        """Let ``duration_s`` s pass under the last command sent."""
        ...
