"""A quadrotor driven by body-frame velocity commands, like the AR.Drone 2.0's ``cmd_vel``.

The model is the closed loop of the drone's onboard velocity controller, not its rotors:

* horizontal: the controller demands the acceleration ``(v_cmd - v) / tau_h`` plus the drag it
  expects in still air (``k * v``); the thrust can only tilt ``max_tilt_rad``, so the demand is
  limited to ``g * tan(max_tilt)``, and the tilt (hence the horizontal thrust ``a``) follows the
  demand with the attitude lag ``tau_tilt``. The air drags with ``k * (v - wind)``::

      dv/dt = a - k (v - wind),    da/dt = (sat((v_cmd - v) / tau_h + k v) - a) / tau_tilt

  In still air and away from the tilt limit this is the second-order response
  ``tau_tilt s^2 + (1 + k tau_tilt) s + 1 / tau_h`` with unit gain (first order with
  ``tau_h`` as ``tau_tilt -> 0``); wind makes the drone drift by ``tau_h * k * wind``; at the
  tilt limit drag sets the terminal speed ``g * tan(max_tilt) / k``.
* vertical: first order, ``dvz/dt = (vz_cmd - vz) / tau_v + k wind_z``, no tilt limit.
* yaw rate: a first-order lag with ``tau_yaw``.

Each fixed step is integrated with the exact solution of these linear laws (matrix exponential,
cached per ``dt``), so it is stable for any ``dt``; wind is held over a step. The tilt limit
holds the demand's direction over a saturated step. The airframe is a sphere of ``radius_m`` for obstacles; every step sweeps it along
the chord of the step it flew, so it cannot tunnel through thin obstacles, and a hit leaves it at the
last safe point with zero velocity and ``collided=True``. The ground (``scene.ground_z``, or
``z = 0`` without a scene) stops the airframe centre: touching it slower than
``max_landing_speed_mps`` is a landing, faster is a crash.

Frames: world ENU (z up); body x forward, y left, z up, rotated from world by ``yaw`` only.

The simulator is one backend of the vehicle interface (:mod:`autocomplete3d.vehicle`, whose
types are re-exported here): its states are :class:`SimState` (the interface's state plus
collision, wind and thrust), and :class:`SimulatedVehicle` is the backend a control loop drives.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
import scipy.linalg

from autocomplete3d.geometry.frames import check_vector3, wrap_angle
from autocomplete3d.vehicle import (
    ARDRONE2,
    GRAVITY_MPS2,
    PRESETS,
    TUM_SIMULATOR,
    Command,
    VehicleParams,
    VehicleState,
    _check_finite,
    _check_positive,
    _read_only_vector3,
    body_from_world,
    command_from_world_velocity,
    world_from_body,
)

if TYPE_CHECKING:
    from autocomplete3d.sim.world import Scene

__all__ = [
    # the vehicle interface, re-exported (the same objects as autocomplete3d.vehicle's)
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
    # the simulator
    "SimState",
    "Wind",
    "Quadrotor",
    "SimulatedVehicle",
    "integration_steps",
]


@dataclass(frozen=True, eq=False)
class SimState(VehicleState):
    """The simulated vehicle's state: the interface's :class:`VehicleState` plus what only the
    simulator knows.

    Parameters
    ----------
    t, position, velocity, yaw, yaw_rate : as in :class:`VehicleState`.
    collided : True once it hit something; it then stays stopped.
    wind_mps : (3,) air velocity at the vehicle (mean wind plus gust), m/s.
    horizontal_thrust_mps2 : (2,) world x, y thrust acceleration the tilt produces, m/s^2.
    """

    collided: bool = False
    wind_mps: np.ndarray = field(default_factory=lambda: np.zeros(3))
    horizontal_thrust_mps2: np.ndarray = field(default_factory=lambda: np.zeros(2))

    def __post_init__(self) -> None:
        a = np.array(self.horizontal_thrust_mps2, dtype=float)
        if a.shape != (2,) or not np.all(np.isfinite(a)):
            raise ValueError(
                f"horizontal_thrust_mps2 must be finite with shape (2,), got {a.tolist()}"
            )
        a.flags.writeable = False
        object.__setattr__(self, "horizontal_thrust_mps2", a)
        super().__post_init__()
        object.__setattr__(self, "collided", bool(self.collided))
        object.__setattr__(self, "wind_mps", _read_only_vector3("wind_mps", self.wind_mps))

    @staticmethod
    def from_state(state: VehicleState) -> SimState:
        """``state`` as a simulator state: itself if it is one, else in still air, not
        collided, with no thrust (how a state read from elsewhere enters the simulator)."""
        if isinstance(state, SimState):
            return state
        if not isinstance(state, VehicleState):
            raise ValueError(f"state must be a VehicleState, got {type(state).__name__}")
        return SimState(t=state.t, position=state.position, velocity=state.velocity,
                        yaw=state.yaw, yaw_rate=state.yaw_rate)

    @property
    def roll_rad(self) -> float:
        """Roll about body x, rad (positive: right side down, pushing the drone right)."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        ax, ay = self.horizontal_thrust_mps2
        return math.atan2(-(-s * ax + c * ay), GRAVITY_MPS2)

    @property
    def pitch_rad(self) -> float:
        """Pitch about body y (left), rad (positive: nose down, pushing the drone forward)."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        ax, ay = self.horizontal_thrust_mps2
        return math.atan2(c * ax + s * ay, GRAVITY_MPS2)


@dataclass(frozen=True, eq=False)
class Wind:
    """Wind: a mean plus isotropic Ornstein-Uhlenbeck gusts (seeded by the vehicle's seed).

    Parameters
    ----------
    mean_mps : (3,) mean air velocity in the world frame, m/s.
    gust_std_mps : stationary standard deviation of each gust component, m/s (0: steady).
    gust_time_constant_s : correlation time of the gusts, s.
    """

    mean_mps: np.ndarray = field(default_factory=lambda: np.zeros(3))
    gust_std_mps: float = 0.0
    gust_time_constant_s: float = 2.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "mean_mps", _read_only_vector3("mean_mps", self.mean_mps))
        std = _check_finite("gust_std_mps", self.gust_std_mps)
        if std < 0.0:
            raise ValueError(f"gust_std_mps must be >= 0, got {std!r}")
        object.__setattr__(self, "gust_std_mps", std)
        object.__setattr__(
            self,
            "gust_time_constant_s",
            _check_positive("gust_time_constant_s", self.gust_time_constant_s),
        )


def _new_state(t, position, velocity, yaw, yaw_rate, collided, wind, thrust) -> SimState:
    """Build a state from values :meth:`Quadrotor.step` has already checked (fast path)."""
    state = object.__new__(SimState)
    position.flags.writeable = False
    velocity.flags.writeable = False
    thrust.flags.writeable = False
    d = state.__dict__
    d["t"] = t
    d["position"] = position
    d["velocity"] = velocity
    d["yaw"] = yaw
    d["yaw_rate"] = yaw_rate
    d["collided"] = collided
    d["wind_mps"] = wind
    d["horizontal_thrust_mps2"] = thrust
    return state


@functools.lru_cache(maxsize=256)
def _transition_maps(k: float, tau: float, tau_a: float, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Matrix exponentials of the horizontal dynamics for one step ``dt`` (cached: ``expm``
    costs far more than a step, and runners use a handful of distinct steps; ``dt`` is
    rounded to 1e-12 s by the caller so float noise in it does not defeat the cache)."""
    out = []
    for limited in (False, True):
        m = np.zeros((5, 5))
        m[0, 1] = 1.0
        m[1, 1], m[1, 2], m[1, 4] = -k, 1.0, k
        m[2, 2] = -1.0 / tau_a
        if limited:
            m[2, 3] = 1.0 / tau_a
        else:
            m[2, 1] = -(1.0 / tau - k) / tau_a
            m[2, 3] = 1.0 / (tau * tau_a)
        a = np.ascontiguousarray(scipy.linalg.expm(m * dt)[:3])
        a.setflags(write=False)
        out.append(a)
    return out[0], out[1]


class Quadrotor:
    """A velocity-controlled quadrotor flying in a scene.

    Parameters
    ----------
    params : limits and response (a preset such as :data:`TUM_SIMULATOR` or :data:`ARDRONE2`).
    scene : obstacles and ground; ``None`` means free space above the ground plane z = 0.
    wind : optional wind; gusts are drawn from ``numpy.random.default_rng(seed)``.
    seed : seed of the gust process; equal seeds and calls give identical flights.
    reuse_clearance : skip the distance query when a clearance measured earlier proves the
        step safe: distances are 1-Lipschitz, so a point at distance ``d`` (or at least ``d``)
        from an obstacle has every point within ``d - r`` of it clear by ``r``. The answers
        are those of a query every step (``False``, kept as the benchmark baseline), only
        cheaper. When the scene exposes ``primitives`` (each with ``signed_distance``), they
        are queried one by one, so only those near the vehicle cost anything; the scene's
        ``signed_distance`` must then be their minimum, as in
        :class:`~autocomplete3d.sim.world.Scene`. Otherwise ``scene.signed_distance`` is
        queried and may be exact or a lower bound of the distance.
    """

    def __init__(
        self,
        params: VehicleParams = TUM_SIMULATOR,
        scene: Scene | None = None,
        wind: Wind | None = None,
        seed: int | None = None,
        *,
        reuse_clearance: bool = True,
    ) -> None:
        if not isinstance(params, VehicleParams):
            raise ValueError(f"params must be a VehicleParams, got {type(params).__name__}")
        if wind is not None and not isinstance(wind, Wind):
            raise ValueError(f"wind must be a Wind or None, got {type(wind).__name__}")
        if scene is not None and not hasattr(scene, "signed_distance"):
            raise ValueError(f"scene must have signed_distance(points), got {type(scene).__name__}")
        self.params = params
        self.scene = scene
        self.wind = wind
        self.seed = seed
        self.ground_z = float(getattr(scene, "ground_z", 0.0)) if scene is not None else 0.0
        self._rng = np.random.default_rng(seed)
        self._a_max = params.max_horizontal_accel_mps2
        # Sample spacing of the swept-sphere check: between samples whose clearance is at least
        # the radius, the airframe overlaps an obstacle by at most spacing / 2 = radius / 4.
        self._spacing = 0.5 * params.radius_m
        self._reuse_clearance = bool(reuse_clearance)
        # Obstacles queried separately, so that a step near one obstacle does not pay for the
        # others: the scene's primitives when it exposes them, else the scene as a whole.
        self._obstacles: tuple = ()
        if scene is not None:
            prims = tuple(getattr(scene, "primitives", ()) or ())
            if reuse_clearance and prims and all(hasattr(q, "signed_distance") for q in prims):
                self._obstacles = prims
            else:
                self._obstacles = (scene,)
        # Per obstacle, the last exactly measured point and its distance (x, y, z, d): valid
        # for any later query because the scene is static. None until first measured.
        self._refs: list[tuple[float, float, float, float] | None] = [None] * len(
            self._obstacles
        )

    # ----------------------------------------------------------------------------- helpers
    def _clearance(self, points: np.ndarray, obstacles=None) -> np.ndarray:
        """Signed distance (n,) m from points (n, 3) to the nearest of ``obstacles`` (default:
        the whole scene; the ground is not an obstacle here)."""
        d = None
        for ob in (self.scene,) if obstacles is None else obstacles:
            dj = np.asarray(ob.signed_distance(points), dtype=float).reshape(-1)
            if dj.shape[0] != points.shape[0]:
                raise ValueError(
                    f"signed_distance returned {dj.shape[0]} distances for "
                    f"{points.shape[0]} points"
                )
            d = dj if d is None else np.minimum(d, dj)
        return d

    def _transitions(self, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """Exact one-step maps (3, 5) of ``[p, v, a, input, wind]`` to ``[p, v, a]`` for one
        horizontal axis: unlimited (input = command velocity) and tilt-limited (input =
        thrust demand). Shared by every vehicle with the same dynamics (see
        :func:`_transition_maps`)."""
        p = self.params
        return _transition_maps(
            p.drag_per_s, p.horizontal_time_constant_s, p.tilt_time_constant_s, round(dt, 12)
        )

    def _gust_step(self, gust: np.ndarray, dt: float) -> np.ndarray:
        w = self.wind
        if w.gust_std_mps == 0.0:
            return gust
        rho = math.exp(-dt / w.gust_time_constant_s)
        return gust * rho + (w.gust_std_mps * math.sqrt(1.0 - rho * rho)) * self._rng.standard_normal(3)

    # --------------------------------------------------------------------------- public API
    def initial_state(self, position, yaw: float = 0.0, t: float = 0.0) -> SimState:
        """Hovering state at ``position`` (3,) m with heading ``yaw`` rad at time ``t`` s.

        Raises ``ValueError`` if the airframe there is below ground or overlaps an obstacle.
        """
        p = check_vector3(position, "position")
        if p[2] < self.ground_z:
            raise ValueError(f"initial position z={p[2]} is below the ground z={self.ground_z}")
        if self.scene is not None:
            clearance = float(self._clearance(p.reshape(1, 3))[0])
            if clearance < self.params.radius_m:
                raise ValueError(
                    f"initial position {p.tolist()} is {clearance:.3f} m from an obstacle, "
                    f"closer than the airframe radius {self.params.radius_m} m"
                )
        wind = np.zeros(3)
        if self.wind is not None:
            wind = self.wind.mean_mps + self.wind.gust_std_mps * self._rng.standard_normal(3)
        return SimState(t=t, position=p, velocity=np.zeros(3), yaw=yaw, wind_mps=wind)

    def step(self, state: VehicleState, command: Command, dt: float) -> SimState:
        """Advance ``state`` by ``dt`` s under ``command`` held constant.

        The command is clipped to the limits of :attr:`params` (horizontal by its norm).
        A collision stops the vehicle at the last safe point with zero velocity and
        ``collided=True``; a collided vehicle stays where it is. A :class:`VehicleState`
        that is not a :class:`SimState` starts in still air (:meth:`SimState.from_state`).
        """
        if not isinstance(state, SimState):
            state = SimState.from_state(state)
        if not isinstance(command, Command):
            raise ValueError(f"command must be a Command, got {type(command).__name__}")
        vx_b, vy_b, vz_c, r_c = command.vx, command.vy, command.vz, command.yaw_rate
        if not (math.isfinite(vx_b) and math.isfinite(vy_b) and math.isfinite(vz_c)
                and math.isfinite(r_c)):
            raise ValueError(f"command must be finite, got {command}")
        dt = float(dt)
        if not (math.isfinite(dt) and dt > 0.0):
            raise ValueError(f"dt must be finite and > 0, got {dt!r}")
        t_new = state.t + dt
        if state.collided:
            return _new_state(t_new, state.position, np.zeros(3), state.yaw, 0.0, True,
                              state.wind_mps, np.zeros(2))
        p = self.params

        # Clip the command to the vehicle's limits.
        h = math.hypot(vx_b, vy_b)
        if h > p.max_horizontal_speed_mps:
            s = p.max_horizontal_speed_mps / h
            vx_b, vy_b = vx_b * s, vy_b * s
        vz_c = min(max(vz_c, -p.max_vertical_speed_mps), p.max_vertical_speed_mps)
        r_c = min(max(r_c, -p.max_yaw_rate_radps), p.max_yaw_rate_radps)

        # Yaw rate: exact first order; yaw is its exact integral.
        r0 = state.yaw_rate
        e_r = math.exp(-dt / p.yaw_time_constant_s)
        r1 = r_c + (r0 - r_c) * e_r
        dyaw = r_c * dt + (r0 - r_c) * p.yaw_time_constant_s * (1.0 - e_r)
        yaw1 = wrap_angle(state.yaw + dyaw)

        # The body command turns with the drone during the step: rotate it by the mid-step yaw.
        yaw_mid = state.yaw + 0.5 * dyaw
        c, s = math.cos(yaw_mid), math.sin(yaw_mid)
        cx, cy = c * vx_b - s * vy_b, s * vx_b + c * vy_b

        wind = state.wind_mps
        if self.wind is not None:
            gust = self._gust_step(wind - self.wind.mean_mps, dt)
            wind_new = self.wind.mean_mps + gust
            wind_new.flags.writeable = False
        else:
            wind_new = wind
        wx, wy, wz = float(wind[0]), float(wind[1]), float(wind[2])
        p0, v0 = state.position, state.velocity
        vx0, vy0, vz0 = float(v0[0]), float(v0[1]), float(v0[2])
        k = p.drag_per_s

        # Horizontal: exact update of [position, velocity, thrust] per axis (see module doc).
        a0 = state.horizontal_thrust_mps2
        x0 = np.array([[float(p0[0]), float(p0[1])], [vx0, vy0], [float(a0[0]), float(a0[1])],
                       [cx, cy], [wx, wy]])
        lin, sat = self._transitions(dt)
        tau = p.horizontal_time_constant_s
        ux, uy = (cx - vx0) / tau + k * vx0, (cy - vy0) / tau + k * vy0
        u = math.hypot(ux, uy)
        h1 = lin @ x0
        if u > self._a_max:
            # Tilt-limited: the thrust chases a demand of fixed direction and the largest size.
            x0[3, 0], x0[3, 1] = ux * self._a_max / u, uy * self._a_max / u
            h_sat = sat @ x0
            # Saturation slows the response: keep whichever update makes less progress along
            # the demand (held for the whole step, the saturated one could overshoot).
            if ((h_sat[1, 0] - vx0) * ux + (h_sat[1, 1] - vy0) * uy
                    < (h1[1, 0] - vx0) * ux + (h1[1, 1] - vy0) * uy):
                h1 = h_sat
        x1, y1 = float(h1[0, 0]), float(h1[0, 1])
        vx1, vy1 = float(h1[1, 0]), float(h1[1, 1])
        ax1, ay1 = float(h1[2, 0]), float(h1[2, 1])
        a1 = math.hypot(ax1, ay1)
        if a1 > self._a_max:
            ax1, ay1 = ax1 * self._a_max / a1, ay1 * self._a_max / a1

        # Vertical: first order with its own time constant (thrust changes fast); exact.
        tau_v = p.vertical_time_constant_s
        e_v = math.exp(-dt / tau_v)
        ssz = vz_c + tau_v * k * wz
        vz1 = ssz + (vz0 - ssz) * e_v
        z0 = float(p0[2])
        z1 = z0 + ssz * dt + (vz0 - ssz) * tau_v * (1.0 - e_v)
        x0, y0 = float(p0[0]), float(p0[1])

        collided = False
        # Ground: the airframe centre cannot go below it; fast contact is a crash.
        if z1 < self.ground_z:
            if -vz1 > p.max_landing_speed_mps or -vz0 > p.max_landing_speed_mps:
                collided = True
            f = (z0 - self.ground_z) / (z0 - z1) if z0 > z1 else 0.0
            if collided:
                x1, y1 = x0 + f * (x1 - x0), y0 + f * (y1 - y0)
            z1 = self.ground_z
            vz1 = max(vz1, 0.0)

        if self.scene is not None:
            hit, safe = self._sweep(x0, y0, z0, x1, y1, z1)
            if hit:
                x1, y1, z1 = safe
                collided = True

        if collided:
            return _new_state(t_new, np.array([x1, y1, z1]), np.zeros(3), yaw1, 0.0, True,
                              wind_new, np.zeros(2))
        return _new_state(t_new, np.array([x1, y1, z1]), np.array([vx1, vy1, vz1]), yaw1, r1,
                          False, wind_new, np.array([ax1, ay1]))

    def _sweep(self, x0, y0, z0, x1, y1, z1) -> tuple[bool, tuple[float, float, float]]:
        """Sweep the airframe sphere along the chord from the old to the new position.

        Returns whether it hit and the last safe position along the chord.
        """
        r = self.params.radius_m
        # Obstacles a previous measurement does not prove clear along the whole chord (the
        # farthest chord point from a reference point is an end point).
        near = []
        for j, ref in enumerate(self._refs):
            if ref is not None:
                far = max(
                    math.sqrt((x0 - ref[0]) ** 2 + (y0 - ref[1]) ** 2 + (z0 - ref[2]) ** 2),
                    math.sqrt((x1 - ref[0]) ** 2 + (y1 - ref[1]) ** 2 + (z1 - ref[2]) ** 2),
                )
                if ref[3] - far >= r:
                    continue
            near.append(j)
        if not near:
            return False, (x1, y1, z1)
        obstacles = [self._obstacles[j] for j in near]
        length = math.sqrt((x1 - x0) ** 2 + (y1 - y0) ** 2 + (z1 - z0) ** 2)
        n = max(1, math.ceil(length / self._spacing))
        frac = np.linspace(0.0, 1.0, n + 1)
        a = np.array([x0, y0, z0])
        b = np.array([x1, y1, z1])
        pts = a + frac[:, None] * (b - a)
        d = None
        for j, ob in zip(near, obstacles, strict=True):
            dj = self._clearance(pts, (ob,))
            if self._reuse_clearance:
                self._refs[j] = (x1, y1, z1, float(dj[-1]))
            d = dj if d is None else np.minimum(d, dj)
        bad = np.flatnonzero(d < r)
        if bad.size == 0:
            return False, (x1, y1, z1)
        i = int(bad[0])
        if i == 0:
            return True, (x0, y0, z0)
        # Bisect between the last safe sample and the first colliding one.
        lo, hi = float(frac[i - 1]), float(frac[i])
        for _ in range(12):
            mid = 0.5 * (lo + hi)
            if self._clearance((a + mid * (b - a)).reshape(1, 3), obstacles)[0] < r:
                hi = mid
            else:
                lo = mid
        q = a + lo * (b - a)
        return True, (float(q[0]), float(q[1]), float(q[2]))


def integration_steps(duration_s: float, sim_rate_hz: float) -> tuple[int, float]:
    """How a simulator integrates ``duration_s`` s at ``sim_rate_hz``: the number of equal
    steps (at least 1, none longer than ``1 / sim_rate_hz`` beyond rounding) and their length,
    s."""
    n = max(1, math.ceil(duration_s * sim_rate_hz - 1e-9))
    return n, duration_s / n


class SimulatedVehicle:
    """The simulator as a :class:`~autocomplete3d.vehicle.SimulatedBackend`: a
    :class:`Quadrotor` and its state, flying the last command sent while time is advanced.

    Parameters
    ----------
    quadrotor : the simulated vehicle (its ``params`` are the backend's).
    state : where it starts (e.g. :meth:`Quadrotor.initial_state`).
    sim_rate_hz : integration rate, Hz (see :func:`integration_steps`).
    """

    def __init__(self, quadrotor: Quadrotor, state: VehicleState,
                 sim_rate_hz: float = 100.0) -> None:
        if not isinstance(quadrotor, Quadrotor):
            raise ValueError(f"quadrotor must be a Quadrotor, got {type(quadrotor).__name__}")
        self.quadrotor = quadrotor
        self.params = quadrotor.params
        self.sim_rate_hz = _check_positive("sim_rate_hz", sim_rate_hz)
        self._state = SimState.from_state(state)
        self._command = Command.hover()

    def state(self) -> SimState:
        """The vehicle's state now."""
        return self._state

    def send(self, command: Command) -> None:
        """Fly ``command`` (held) from now on."""
        if not isinstance(command, Command):
            raise ValueError(f"command must be a Command, got {type(command).__name__}")
        self._command = command

    def advance(self, duration_s: float) -> None:
        """Integrate ``duration_s`` s (> 0) under the last command sent."""
        duration_s = float(duration_s)
        if not (math.isfinite(duration_s) and duration_s > 0.0):
            raise ValueError(f"duration_s must be finite and > 0, got {duration_s!r}")
        n, dt = integration_steps(duration_s, self.sim_rate_hz)
        state, cmd, step = self._state, self._command, self.quadrotor.step
        for _ in range(n):
            state = step(state, cmd, dt)
        self._state = state
