"""The project's own simulated pilots (:mod:`autocomplete3d.sim.pilots`) with an approach.

A :class:`~autocomplete3d.sim.pilots.SimulatedPilot` flies an orbit from its start. Before it,
:class:`ProjectOperator` flies the approach legs with a plain pursuit that uses the pilot's
own reaction delay, correction gain, cruise speed, dead zone and stick resolution, and hands
the sticks to the pilot when it arrives at the orbit's start.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np

from autocomplete3d.sim.operators.approach import LegKind, Mission, Phase, wrap_mod
from autocomplete3d.sim.operators.base import Operator
from autocomplete3d.sim.pilots import PilotParams, SimulatedPilot, joystick_from_hand
from autocomplete3d.sim.vehicle import Command, VehicleState

__all__ = ["ProjectOperator"]


class ProjectOperator(Operator):
    """A project pilot flying an approach and then its orbit; one :meth:`step` per joystick
    sample (at the pilot's ``sample_rate_hz``); ``params`` a :class:`PilotParams`."""

    params_type = PilotParams
    params: PilotParams

    @property
    def control_rate_hz(self) -> float:
        return self.params.sample_rate_hz

    def reset(self) -> None:
        self.mission = Mission(self.task, self.approach, arrive_m=0.4)
        self.pilot = SimulatedPilot(self.params, self.task, self.vehicle_params, seed=self.seed)
        self._seen: deque = deque()

    @property
    def done(self) -> bool:
        return self.pilot.done

    def step(self, t: float, state: VehicleState) -> Command:
        if self.mission.orbit_start_t is None:
            self._seen.append((t, state.position.copy(), float(state.yaw)))
            while len(self._seen) > 1 and self._seen[1][0] <= t - self.params.reaction_delay_s:
                self._seen.popleft()
            _, p, yaw = self._seen[0]
            ref = self.mission.update(t, p)
            if ref.phase is Phase.APPROACH:
                return self._approach(ref, p, yaw)
        cmd = self.pilot.step(t, state)
        return Command.hover() if cmd is None else cmd

    def _approach(self, ref, p: np.ndarray, yaw: float) -> Command:
        pp, vp = self.params, self.vehicle_params
        if ref.leg is LegKind.HOVER:
            speed = 0.0
        elif ref.leg is LegKind.CLIMB:
            speed = min(0.8 * vp.max_vertical_speed_mps, 0.8 * ref.remaining_m + 0.05)
        else:
            speed = min(1.4 * pp.cruise_speed_mps, pp.cruise_speed_mps * 0.5 + 0.7
                        * ref.remaining_m)
        wish = speed * ref.direction + pp.correction_gain * (ref.target - p)
        h = math.hypot(wish[0], wish[1])
        if ref.leg is LegKind.TRANSIT and h > 0.3:
            r = pp.yaw_gain * wrap_mod(math.atan2(wish[1], wish[0]) - yaw)
        else:
            r = 0.0
        c, s = math.cos(yaw), math.sin(yaw)
        body = np.array([c * wish[0] + s * wish[1], -s * wish[0] + c * wish[1], wish[2], r])
        stick = joystick_from_hand(np.clip(body / self._scale, -1, 1), pp.deadzone,
                                   pp.quantisation_bits)
        cmd = np.asarray(stick, dtype=float) * self._scale
        return Command(vx=float(cmd[0]), vy=float(cmd[1]), vz=float(cmd[2]),
                       yaw_rate=float(cmd[3]))
