"""The multi-rate closed loop: the plant at its own rate, the controller at its own, zero-order hold between.

The runner only composes parts through their interfaces (taxitest.interfaces): it does not know which
plant or controller it drives. Safety is judged on the plant's states at every plant step.
"""

from __future__ import annotations

import math
import time
import traceback
from dataclasses import dataclass, field
from typing import Callable, Sequence

import numpy as np

from taxitest.interfaces import Controller, Plant, PlantState, Pose, RunInfo, Sink, StepRecord
from taxitest.safety_monitor import SafetyMonitor


@dataclass
class Outcome:
    """How a run ended. status: reached_goal | timeout | plant_stopped | error | interrupted."""

    status: str
    stopped_at: float  # simulated time [s]
    reason: str = ""
    time_to_goal: float | None = None
    wall_s: float = 0.0
    traceback: str = ""


@dataclass
class StepStats:
    """Safety over the plant steps of one control interval (the hold); each plant state counted once."""

    h_ref_min: float = math.inf
    h_obs_min: float = math.inf
    violation_s: float = 0.0


@dataclass
class Loop:
    plant: Plant
    controller: Controller
    monitor: SafetyMonitor
    start: Pose
    duration: float  # [s] the longest the run may take
    goal: np.ndarray  # [m]
    goal_tolerance: float  # [m]
    info: RunInfo
    sinks: Sequence[Sink] = ()
    on_step: Callable[[StepRecord, StepStats], None] | None = None  # the recorder
    pacer: object | None = None  # has wait_until(t_sim)
    progress: Callable[[float], None] | None = None
    earliest_goal_time: float = 0.0  # [s] the goal counts only after this (a route may pass near its end)
    measure: Callable[[float, PlantState], np.ndarray] | None = None  # what the controller sees; None: the truth
    _t: float = field(default=0.0, init=False)

    def run(self) -> Outcome:
        wall0 = time.perf_counter()
        for sink in self.sinks:
            sink.start(self.info)
        try:
            outcome = self._loop()
        except Exception as exc:  # noqa: BLE001 - a failing part must not lose the log
            outcome = Outcome("error", self._t, f"{type(exc).__name__}: {exc}", traceback=traceback.format_exc())
        except KeyboardInterrupt:  # Ctrl-C: stop, and keep what was logged
            outcome = Outcome("interrupted", self._t, "interrupted by the user")
        finally:
            for sink in self.sinks:
                sink.close()
        outcome.wall_s = time.perf_counter() - wall0
        return outcome

    def _loop(self) -> Outcome:
        plant, controller = self.plant, self.controller
        hold = max(1, round(controller.dt / plant.dt))
        state = plant.reset(self.start)
        if state.status:
            return Outcome("plant_stopped", state.t, state.status)
        n_steps = int(math.ceil(self.duration / plant.dt - 1e-9))
        pending: tuple | None = None
        held_t: list[float] = []  # the plant states of the current hold, judged together when it ends
        held_p: list[np.ndarray] = []
        u = np.zeros(2)
        goal_x, goal_y = float(self.goal[0]), float(self.goal[1])
        for k in range(n_steps + 1):
            t = k * plant.dt
            self._t = t
            p = state.x[:2]
            control = k % hold == 0
            reached = t >= self.earliest_goal_time and math.hypot(p[0] - goal_x, p[1] - goal_y) <= self.goal_tolerance
            final = reached or k == n_steps
            if pending is not None and (not control or final):
                held_t.append(t)
                held_p.append(p)
            if final:
                if pending is not None:
                    self._emit(pending, held_t, held_p)
                if reached:
                    return Outcome("reached_goal", t, "", time_to_goal=t)
                return Outcome("timeout", t, f"goal not reached within {self.duration:g} s")
            if control:
                if pending is not None:
                    self._emit(pending, held_t, held_p)
                seen = state.x if self.measure is None else self.measure(t, state)
                u, cinfo = controller.make_step(t, seen.copy())
                pending = (t, state, u, cinfo, seen)
                held_t, held_p = [t], [p]
                if self.pacer is not None:
                    self.pacer.wait_until(t)
                if self.progress is not None:
                    self.progress(t)
            state = plant.step(u)
            x = state.x
            if state.status or not math.isfinite(x[0] + x[1] + x[2] + x[3] + x[4] + x[5]):
                self._t = state.t
                self._emit(pending, held_t, held_p)
                return Outcome("plant_stopped", state.t, state.status or "plant state is not finite (NaN or inf)")
        raise AssertionError("unreachable: the loop returns at its last step")

    def _emit(self, pending, held_t: list[float], held_p: list[np.ndarray]):
        t, state, u, cinfo, seen = pending
        h_ref, h_obs, ref = self.monitor.evaluate(np.asarray(held_t), np.asarray(held_p))
        unsafe = (h_ref < 0) | (h_obs < 0)
        stats = StepStats(float(h_ref.min()), float(h_obs.min()), float(np.count_nonzero(unsafe)) * self.plant.dt)
        _, cross = self.monitor.reference.project(state.x[:2])
        record = StepRecord(
            t=t, x=state.x, u=np.asarray(u, dtype=float), p_ref=ref.p[0], theta_ref=float(ref.theta[0]),
            h_ref=float(h_ref[0]), h_obs_min=float(h_obs[0]), cross_track=float(cross), info=cinfo, raw=state.raw,
            x_est=seen,
        )
        if self.on_step is not None:
            self.on_step(record, stats)
        for sink in self.sinks:
            sink.update(record)
