"""The multi-rate closed loop: the plant at its own rate, the controller at its own, zero-order hold between.

The runner only composes parts through their interfaces (taxitest.interfaces): it does not know which
plant or controller it drives. Safety is judged on the plant's states at every plant step; a state,
command or barrier value that is not finite is a violation and stops the run ("non_finite"). An OS
error (a full disk under the log) stops it as "io_error"; Ctrl-C and SIGTERM as "interrupted". Every
way out keeps the rows logged so far.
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
    """How a run ended. status: reached_goal | timeout | plant_stopped | non_finite | io_error | error |
    interrupted."""

    status: str
    stopped_at: float  # simulated time [s]
    reason: str = ""
    time_to_goal: float | None = None
    wall_s: float = 0.0
    traceback: str = ""


@dataclass
class StepStats:
    """Safety over the plant steps of one control interval (the hold); each plant state counted once."""

    h_ref_min: float = math.inf  # [m²]; NaN when a value was not finite
    h_obs_min: float = math.inf  # [m²]; +inf when the scenario has no obstacles, NaN when a value was not finite
    violation_s: float = 0.0  # [s] plant steps unsafe or not finite, times the plant step
    finite: bool = True  # every position and barrier value of the hold was finite
    robustness_min: float = math.inf  # [m] least safety margin (SafetyMonitor.robustness); -inf if not finite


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
    progress: Callable[[float, float], None] | None = None  # called with t [s] and the route progress s [m]
    earliest_goal_time: float = 0.0  # [s] the goal counts only after this (a route may pass near its end)
    measure: Callable[[float, PlantState], np.ndarray] | None = None  # what the controller sees; None: the truth
    _t: float = field(default=0.0, init=False)

    def run(self) -> Outcome:
        wall0 = time.perf_counter()
        for sink in self.sinks:
            sink.start(self.info)
        try:
            outcome = self._loop()
        except OSError as exc:  # a full disk under the log, a vanished folder: a fault, not bad input
            where = f"{exc.filename}: " if exc.filename else ""
            outcome = Outcome("io_error", self._t, f"{where}{exc.strerror or exc}", traceback=traceback.format_exc())
        except Exception as exc:  # noqa: BLE001 - a failing part must not lose the log
            outcome = Outcome("error", self._t, f"{type(exc).__name__}: {exc}", traceback=traceback.format_exc())
        except KeyboardInterrupt as exc:  # Ctrl-C or SIGTERM (taxitest.interrupts): stop, keep what was logged
            outcome = Outcome("interrupted", self._t, str(exc) or "interrupted by the user")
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
        if not np.all(np.isfinite(state.x)):
            return Outcome("non_finite", state.t, "the plant's initial state is not finite (NaN or inf)")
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
                if pending is not None and not self._emit(pending, held_t, held_p):
                    return self._non_finite(t)
                if reached:
                    return Outcome("reached_goal", t, "", time_to_goal=t)
                return Outcome("timeout", t, f"goal not reached within {self.duration:g} s")
            if control:
                if pending is not None and not self._emit(pending, held_t, held_p, after=(t, p)):
                    return self._non_finite(t)
                seen = state.x if self.measure is None else self.measure(t, state)
                if not np.all(np.isfinite(seen)):
                    return Outcome("non_finite", t, "the state the controller sees (the estimate) is not finite")
                u, cinfo = controller.make_step(t, seen.copy())
                pending = (t, state, u, cinfo, seen)
                held_t, held_p = [t], [p]
                if not np.all(np.isfinite(u)):
                    self._emit(pending, held_t, held_p)
                    return Outcome("non_finite", t, f"the controller's command {list(map(float, u))} is not finite")
                if self.pacer is not None:
                    self.pacer.wait_until(t)
            state = plant.step(u)
            x = state.x
            finite = math.isfinite(x[0] + x[1] + x[2] + x[3] + x[4] + x[5])
            if state.status or not finite:
                self._t = state.t
                held_t.append(state.t)  # the last state is judged too (a non-finite one is a violation)
                held_p.append(state.x[:2])
                self._emit(pending, held_t, held_p)
                if not finite:
                    return Outcome("non_finite", state.t, "the plant's state is not finite (NaN or inf)")
                return Outcome("plant_stopped", state.t, state.status)
        raise AssertionError("unreachable: the loop returns at its last step")

    def _non_finite(self, t: float) -> Outcome:
        return Outcome("non_finite", t, "a barrier value is not finite (NaN or inf)")

    def _emit(self, pending, held_t: list[float], held_p: list[np.ndarray], after=None) -> bool:
        """Judge the hold's plant states (and their steps, up to `after`, the next hold's first state), log and
        stream its control step; False when a value was not finite."""
        t, state, u, cinfo, seen = pending
        held_t, held_p = np.asarray(held_t), np.asarray(held_p)
        judged = self.monitor.judge(held_t, held_p, trajectory=True, after=after)
        h_obs_min = judged.h_obs_min
        robustness = (float(self.monitor.robustness(held_t, held_p, judged.ref.p, trajectory=True, after=after).min())
                      if judged.finite else -math.inf)
        stats = StepStats(judged.h_ref_min, math.inf if h_obs_min is None else h_obs_min,
                          float(np.count_nonzero(judged.unsafe)) * self.plant.dt, judged.finite, robustness)
        s, cross = self.monitor.reference.project_at(t, state.x[:2])  # the phase's path at t
        record = StepRecord(
            t=t, x=state.x, u=np.asarray(u, dtype=float), p_ref=judged.ref.p[0], theta_ref=float(judged.ref.theta[0]),
            h_ref=float(judged.h_ref[0]), h_obs_min=math.inf if judged.h_obs is None else float(judged.h_obs[0]),
            cross_track=float(cross), info=cinfo, raw=state.raw, x_est=seen,
        )
        if self.on_step is not None:
            self.on_step(record, stats)
        for sink in self.sinks:
            sink.update(record)
        if self.progress is not None:
            self.progress(t, s)
        return judged.finite
