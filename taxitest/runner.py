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
class Stack:
    """One vehicle's closed loop, one plant step at a time: plant, controller (with what it sees, measure),
    safety monitor, recorder (on_step) and sinks. Loop runs one; taxitest.traffic.loop runs several.

    begin() resets the plant at the start pose; advance() does one plant step (and the control step when one
    is due, then the pacer), judging each control interval's plant states when it ends; it returns an Outcome
    when this vehicle's run ends: reached_goal, timeout (after n_steps plant steps), plant_stopped or
    non_finite. abort() judges and logs the interval in progress when the run stops for another reason.
    Times are on the run's clock: the stack's state at plant step k is at start_time + k dt.
    """

    plant: Plant
    controller: Controller
    monitor: SafetyMonitor
    start: Pose
    goal: np.ndarray  # [m]
    goal_tolerance: float  # [m]
    n_steps: int  # plant steps at most
    info: RunInfo
    start_time: float = 0.0  # [s] on the run's clock
    earliest_goal_time: float = 0.0  # [s] the goal counts only after this (a route may pass near its end)
    measure: Callable[[float, PlantState], np.ndarray] | None = None  # what the controller sees; None: the truth
    on_step: Callable[[StepRecord, StepStats], None] | None = None  # the recorder
    sinks: Sequence[Sink] = ()
    progress: Callable[[float, float], None] | None = None  # called with t [s] and the route progress s [m]
    pacer: object | None = None  # has wait_until(t_sim)
    duration: float | None = None  # [s] the run's time limit, for the timeout's reason (default: n_steps dt)
    state: PlantState | None = field(default=None, init=False)
    k: int = field(default=0, init=False)  # plant steps done
    t_control: float = field(default=0.0, init=False)  # [s] of the last control step
    _hold: int = field(default=1, init=False)
    _pending: tuple | None = field(default=None, init=False)
    _held_t: list = field(default_factory=list, init=False)  # the plant states of the current hold, judged together
    _held_p: list = field(default_factory=list, init=False)  # their positions (x, y) [m] as plain floats
    _u: np.ndarray = field(default_factory=lambda: np.zeros(2), init=False)
    _goal_xy: tuple = field(default=(0.0, 0.0), init=False)  # [m] the goal as plain floats (read every plant step)
    _xy: tuple = field(default=(0.0, 0.0), init=False)  # [m] the current state's position as plain floats

    @property
    def t(self) -> float:
        """[s] on the run's clock, of the current state."""
        return self.start_time + self.k * self.plant.dt

    def begin(self) -> Outcome | None:
        """Reset the plant at the start pose; an Outcome when that fails."""
        self._hold = max(1, round(self.controller.dt / self.plant.dt))
        self._goal_xy = (float(self.goal[0]), float(self.goal[1]))
        self.state = state = self.plant.reset(self.start)
        if state.status:
            return Outcome("plant_stopped", state.t, state.status)
        if not _all_finite(state.x):
            return Outcome("non_finite", state.t, "the plant's initial state is not finite (NaN or inf)")
        self._xy = (float(state.x[0]), float(state.x[1]))
        return None

    def control_due(self) -> bool:
        return self.k % self._hold == 0

    def advance(self) -> Outcome | None:
        """One plant step (after the control step when one is due); an Outcome when this vehicle's run ends."""
        k, state = self.k, self.state
        t = self.start_time + k * self.plant.dt
        p = self._xy
        control = k % self._hold == 0
        goal_x, goal_y = self._goal_xy
        reached = t >= self.earliest_goal_time and math.hypot(p[0] - goal_x, p[1] - goal_y) <= self.goal_tolerance
        final = reached or k == self.n_steps
        if self._pending is not None and (not control or final):
            self._held_t.append(t)
            self._held_p.append(p)
        if final:
            if self._pending is not None and not self._emit():
                return _non_finite(t)
            if reached:
                return Outcome("reached_goal", t, "", time_to_goal=t)
            limit = self.duration if self.duration is not None else self.n_steps * self.plant.dt
            return Outcome("timeout", t, f"goal not reached within {limit:g} s")
        if control:
            if self._pending is not None and not self._emit(after=(t, p)):
                return _non_finite(t)
            seen = state.x if self.measure is None else self.measure(t, state)
            if not _all_finite(seen):
                return Outcome("non_finite", t, "the state the controller sees (the estimate) is not finite")
            u, cinfo = self.controller.make_step(t, seen.copy())
            self._u, self.t_control = u, t
            self.plant.begin_hold()
            self._pending = (t, state, u, cinfo, seen)
            self._held_t, self._held_p = [t], [p]
            if not _all_finite(u):
                self._emit()
                return Outcome("non_finite", t, f"the controller's command {list(map(float, u))} is not finite")
            if self.pacer is not None:
                self.pacer.wait_until(t)
        self.state = state = self.plant.step(self._u)
        self.k += 1
        x = state.x.tolist()
        self._xy = p = (x[0], x[1])
        finite = math.isfinite(sum(x))  # NaN or inf anywhere makes the sum non-finite
        if state.status or not finite:
            self._held_t.append(state.t + self.start_time)  # the last state is judged too (a non-finite one is a
            self._held_p.append(p)  # violation)
            self._emit()
            if not finite:
                return Outcome("non_finite", state.t + self.start_time, "the plant's state is not finite (NaN or inf)")
            return Outcome("plant_stopped", state.t + self.start_time, state.status)
        return None

    def abort(self) -> None:
        """The run stops for another reason (another vehicle, a deadlock): judge and log the interval in progress."""
        if self._pending is not None and self.state is not None:
            if self._held_t[-1] < self.t:
                self._held_t.append(self.t)
                self._held_p.append(self._xy)
            self._emit()

    def _emit(self, after=None) -> bool:
        """Judge the hold's plant states (and their steps, up to `after`, the next hold's first state), log and
        stream its control step; False when a value was not finite."""
        t, state, u, cinfo, seen = self._pending
        self._pending = None
        # the positions as the list of (x, y) float pairs they are (judge() takes it as it is)
        judged = self.monitor.judge(np.asarray(self._held_t), self._held_p, trajectory=True, after=after, margin=True)
        h_obs_min = judged.h_obs_min
        stats = StepStats(judged.h_ref_min, math.inf if h_obs_min is None else h_obs_min,
                          float(judged.unsafe_count) * self.plant.dt, judged.finite, judged.margin_min)
        s, cross = self.monitor.reference.project_at(t, self._held_p[0])  # the phase's path at t
        h_ref, h_obs = judged.values[0], judged.values[1]
        record = StepRecord(
            t=t, x=state.x, u=np.asarray(u, dtype=float), p_ref=judged.ref.p[0], theta_ref=float(judged.ref.theta[0]),
            h_ref=h_ref[0], h_obs_min=math.inf if h_obs is None else h_obs[0],
            cross_track=float(cross), info=cinfo, raw=state.raw, x_est=seen,
        )
        if self.on_step is not None:
            self.on_step(record, stats)
        for sink in self.sinks:
            sink.update(record)
        if self.progress is not None:
            self.progress(t, s)
        return judged.finite


def _all_finite(values) -> bool:
    """Every value of an array (a state, a command) is finite; a sum that overflows is checked value by value."""
    v = np.asarray(values, dtype=float).ravel().tolist()
    return math.isfinite(sum(v)) or all(map(math.isfinite, v))


def _non_finite(t: float) -> Outcome:
    return Outcome("non_finite", t, "a barrier value is not finite (NaN or inf)")


@dataclass
class Loop:
    """One vehicle's run: its Stack stepped from the start until it ends, sinks started and closed around it."""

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
        stack = Stack(
            plant=self.plant, controller=self.controller, monitor=self.monitor, start=self.start, goal=self.goal,
            goal_tolerance=self.goal_tolerance, n_steps=int(math.ceil(self.duration / self.plant.dt - 1e-9)),
            info=self.info, earliest_goal_time=self.earliest_goal_time, measure=self.measure, on_step=self.on_step,
            sinks=self.sinks, progress=self.progress, pacer=self.pacer, duration=self.duration,
        )
        failed = stack.begin()
        if failed is not None:
            return failed
        while True:
            self._t = stack.t
            outcome = stack.advance()
            if outcome is not None:
                return outcome
