"""One vehicle's closed loop as a step machine: plant, controller (with its sensors), safety monitor, recorder.

begin() resets the plant at the start pose; advance() does one plant step (and the control step when one is
due), judging each control interval's plant states when it ends, exactly like taxitest.runner.Loop; it
returns an Outcome when this vehicle's run ends (reached_goal, timeout, plant_stopped). abort() judges and
logs what is pending when the run stops for another reason. Times are on the run's clock: the stack starts
at start_time.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable, Sequence

import numpy as np

from taxitest.interfaces import Controller, Plant, PlantState, Pose, RunInfo, Sink, StepRecord
from taxitest.runner import Outcome, StepStats
from taxitest.safety_monitor import SafetyMonitor
from taxitest.traffic.prediction import Plan


@dataclass
class Stack:
    plant: Plant
    controller: Controller
    monitor: SafetyMonitor
    start: Pose
    goal: np.ndarray  # [m]
    goal_tolerance: float  # [m]
    n_steps: int  # plant steps at most
    info: RunInfo
    start_time: float = 0.0  # [s] on the run's clock
    earliest_goal_time: float = 0.0  # [s]
    measure: Callable[[float, PlantState], np.ndarray] | None = None
    on_step: Callable[[StepRecord, StepStats], None] | None = None
    sinks: Sequence[Sink] = ()
    state: PlantState | None = field(default=None, init=False)
    k: int = field(default=0, init=False)
    s: float = field(default=0.0, init=False)  # along-track progress at the last logged step [m]
    _hold: int = field(default=1, init=False)
    _pending: tuple | None = field(default=None, init=False)
    _held_t: list = field(default_factory=list, init=False)
    _held_p: list = field(default_factory=list, init=False)
    _u: np.ndarray = field(default_factory=lambda: np.zeros(2), init=False)
    _t_control: float = field(default=0.0, init=False)

    @property
    def t(self) -> float:
        """[s] on the run's clock, of the current state."""
        return self.start_time + self.k * self.plant.dt

    def begin(self) -> Outcome | None:
        self._hold = max(1, round(self.controller.dt / self.plant.dt))
        self.state = self.plant.reset(self.start)
        if self.state.status:
            return Outcome("plant_stopped", self.t, self.state.status)
        return None

    def control_due(self) -> bool:
        return self.k % self._hold == 0

    def predicted_plan(self) -> Plan | None:
        """The controller's last predicted trajectory as a Plan on the run's clock (None: it makes none)."""
        predicted = getattr(self.controller, "predicted", None)
        got = predicted() if predicted is not None else None
        if got is None:
            return None
        states = got[0]
        return Plan.from_states(self._t_control + self.controller.dt * np.arange(len(states)), states)

    def advance(self) -> Outcome | None:
        """One plant step; an Outcome when this vehicle's run ends."""
        k, state = self.k, self.state
        t = self.t
        p = state.x[:2]
        control = k % self._hold == 0
        goal_x, goal_y = float(self.goal[0]), float(self.goal[1])
        reached = t >= self.earliest_goal_time and math.hypot(p[0] - goal_x, p[1] - goal_y) <= self.goal_tolerance
        final = reached or k == self.n_steps
        if self._pending is not None and (not control or final):
            self._held_t.append(t)
            self._held_p.append(p)
        if final:
            if self._pending is not None:
                self._emit()
            if reached:
                return Outcome("reached_goal", t, "", time_to_goal=t)
            return Outcome("timeout", t, f"goal not reached by t = {t:g} s")
        if control:
            if self._pending is not None:
                self._emit()
            seen = state.x if self.measure is None else self.measure(t, state)
            u, cinfo = self.controller.make_step(t, seen.copy())
            self._u, self._t_control = u, t
            self._pending = (t, state, u, cinfo, seen)
            self._held_t, self._held_p = [t], [p]
        self.state = state = self.plant.step(self._u)
        self.k += 1
        x = state.x
        if state.status or not math.isfinite(x[0] + x[1] + x[2] + x[3] + x[4] + x[5]):
            self._emit()
            return Outcome("plant_stopped", self.t, state.status or "plant state is not finite (NaN or inf)")
        return None

    def abort(self) -> None:
        """The run stops for another reason: judge and log the control interval in progress."""
        if self._pending is not None:
            self._held_t.append(self.t)
            self._held_p.append(self.state.x[:2])
            self._emit()

    def _emit(self) -> None:
        t, state, u, cinfo, seen = self._pending
        self._pending = None
        h_ref, h_obs, ref = self.monitor.evaluate(np.asarray(self._held_t), np.asarray(self._held_p))
        unsafe = (h_ref < 0) | (h_obs < 0)
        stats = StepStats(float(h_ref.min()), float(h_obs.min()), float(np.count_nonzero(unsafe)) * self.plant.dt)
        s, cross = self.monitor.reference.project(state.x[:2])
        self.s = s
        record = StepRecord(
            t=t, x=state.x, u=np.asarray(u, dtype=float), p_ref=ref.p[0], theta_ref=float(ref.theta[0]),
            h_ref=float(h_ref[0]), h_obs_min=float(h_obs[0]), cross_track=float(cross), info=cinfo, raw=state.raw,
            x_est=seen,
        )
        if self.on_step is not None:
            self.on_step(record, stats)
        for sink in self.sinks:
            sink.update(record)
