"""The traffic loop: every vehicle's own closed loop (taxitest.runner.Stack), stepped in time order in one loop.

Each aircraft's stack steps its plant at its own rate and its controller at its own; the loop always advances
the stack whose state is the earliest, so every controller sees the others as they are at its own time (or one
plant step later at most). Before a controller steps, the feeds of the others are refreshed: an aircraft that
broadcasts (cooperative) gives its controller's prediction (an MPC's predicted states; else its reference
over PLAN_HORIZON_S), one that does not is seen at constant velocity; an aircraft that has not started stands
at its start, one that has arrived stands where it stopped. Ground vehicles follow their scripts.

Safety between vehicles is judged on plant states by a SeparationMonitor (separation.csv), every
DEADLOCK_CHECK_S the DeadlockDetector looks for aircraft that wait for each other. The run ends when every
aircraft has reached its goal (reached_goal), when one stops early (its status: plant_stopped, non_finite,
error, ...), at a deadlock (deadlock), or when the time is up (timeout).
"""

from __future__ import annotations

import math
import time
import traceback
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from taxitest.interfaces import ControlInfo, RunInfo, StepRecord
from taxitest.runner import Outcome, Stack, StepStats
from taxitest.traffic.deadlock import DeadlockDetector, Member
from taxitest.traffic.prediction import Plan
from taxitest.traffic.separation import SeparationMonitor

PLAN_HORIZON_S = 5.0  # [s] a broadcast plan made from a reference or a vehicle's script
PLAN_STEP_S = 0.25  # [s]
SEPARATION_FLUSH_S = 1.0  # [s] of simulated time between evaluations of the separation
DEADLOCK_CHECK_S = 0.5  # [s]
VEHICLE_LOG_HZ = 10.0  # rows per second in a ground vehicle's log
STOP_SPEED = 0.2  # [m/s]


@dataclass
class AircraftRun:
    """One aircraft in the loop: its stack and what traffic needs of it."""

    name: str
    stack: Stack
    start_time: float  # [s]
    cooperative: bool
    reference: object
    outcome: Outcome | None = None
    started: bool = False


@dataclass
class VehicleRun:
    name: str
    vehicle: object  # taxitest.traffic.vehicles.GroundVehicle
    cooperative: bool
    on_step: Callable | None = None  # its recorder
    frame_info: RunInfo | None = None
    sinks: tuple = ()
    _next_row: float = 0.0


@dataclass
class TrafficOutcome:
    outcome: Outcome  # of the whole run
    aircraft: dict[str, Outcome]  # of each aircraft
    deadlock: object | None = None


@dataclass
class TrafficLoop:
    aircraft: list[AircraftRun]  # the ego first
    vehicles: list[VehicleRun]
    feeds: dict  # name -> PlanFeed
    separation: SeparationMonitor
    deadlock: DeadlockDetector
    duration: float  # [s]
    on_separation: Callable[[list], None] | None = None  # gets the monitor's windows after each evaluation
    _t: float = field(default=0.0, init=False)

    def run(self) -> TrafficOutcome:
        wall0 = time.perf_counter()
        sinks = [s for a in self.aircraft for s in a.stack.sinks] + [s for v in self.vehicles for s in v.sinks]
        for a in self.aircraft:
            for sink in a.stack.sinks:
                sink.start(a.stack.info)
        deadlock = None
        try:
            outcome, deadlock = self._loop()
        except OSError as exc:
            where = f"{exc.filename}: " if exc.filename else ""
            outcome = Outcome("io_error", self._t, f"{where}{exc.strerror or exc}", traceback=traceback.format_exc())
        except Exception as exc:  # noqa: BLE001 - a failing part must not lose the logs
            outcome = Outcome("error", self._t, f"{type(exc).__name__}: {exc}", traceback=traceback.format_exc())
        except KeyboardInterrupt as exc:
            outcome = Outcome("interrupted", self._t, str(exc) or "interrupted by the user")
        finally:
            for sink in sinks:
                sink.close()
        try:
            self.separation.close(self._t)
            if self.on_separation is not None:
                self.on_separation(self.separation.windows)
        except OSError as exc:  # the separation log cannot be completed: the run is an io_error
            if outcome.status != "io_error":
                where = f"{exc.filename}: " if exc.filename else ""
                outcome = Outcome("io_error", outcome.stopped_at, f"{where}{exc.strerror or exc}",
                                  traceback=traceback.format_exc())
        outcome.wall_s = time.perf_counter() - wall0
        each = {}
        for a in self.aircraft:
            stopped = a.stack.t if a.started else outcome.stopped_at  # one not started waited until the run stopped
            o = a.outcome or Outcome(outcome.status, stopped, outcome.reason or "stopped with the run")
            o.wall_s = outcome.wall_s
            each[a.name] = o
        return TrafficOutcome(outcome, each, deadlock)

    # ------------------------------------------------------------------------------------------------
    def _loop(self):
        for a in self.aircraft:
            self.separation.add(a.name, 0.0, (a.stack.start.x, a.stack.start.y))
        next_flush, next_check = SEPARATION_FLUSH_S, DEADLOCK_CHECK_S
        while True:
            live = [a for a in self.aircraft if a.outcome is None]
            if not live:
                return Outcome("reached_goal", self._t, "", time_to_goal=self._t), None
            a = min(live, key=lambda r: r.start_time if not r.started else r.stack.t)
            t = a.start_time if not a.started else a.stack.t
            self._t = t
            self._vehicles_until(t)
            if t >= next_flush:
                self._flush(t)
                next_flush = t + SEPARATION_FLUSH_S
            if t >= next_check:
                found = self.deadlock.update(t, self._members(t))
                next_check = t + DEADLOCK_CHECK_S
                if found is not None:
                    self._stop_all(t)
                    return Outcome("deadlock", t, found.reason), found
            if not a.started:
                a.started = True
                failed = a.stack.begin()
                self.separation.add(a.name, a.stack.t, a.stack.state.x[:2])
                if failed is not None:
                    return self._ended(a, failed)
                continue
            if a.stack.control_due():
                self._refresh_feeds(a, t)
            ended = a.stack.advance()
            self.separation.add(a.name, a.stack.t, a.stack.state.x[:2])
            if ended is not None:
                result = self._ended(a, ended)
                if result is not None:
                    return result

    def _ended(self, a: AircraftRun, outcome: Outcome):
        """An aircraft's own run ended: reached its goal (it stands there from now on), or it stopped the run."""
        a.outcome = outcome
        x = a.stack.state.x
        self.feeds[a.name].update(Plan.standing(a.stack.t, x[:2]))
        if outcome.status == "reached_goal":
            return None
        self._stop_all(a.stack.t)
        reason = f"{a.name}: {outcome.reason or outcome.status}"
        return Outcome(outcome.status, a.stack.t, reason, traceback=outcome.traceback), None

    def _stop_all(self, t: float) -> None:
        for a in self.aircraft:
            if a.outcome is None and a.started:
                a.stack.abort()

    def _refresh_feeds(self, me: AircraftRun, t: float) -> None:
        for o in self.aircraft:
            if o is me or o.outcome is not None:
                continue
            feed = self.feeds[o.name]
            if not o.started:
                feed.update(Plan.standing(t, (o.stack.start.x, o.stack.start.y)))
                continue
            x, to = o.stack.state.x, o.stack.t
            if not o.cooperative:
                feed.update(Plan.constant_velocity(to, x[:2], x[2:4]))
                continue
            plan = _predicted_plan(o.stack)
            if plan is None:
                times = to + PLAN_STEP_S * np.arange(int(PLAN_HORIZON_S / PLAN_STEP_S) + 1)
                smp = o.reference.sample(times)
                plan = Plan(times, np.asarray(smp.p), np.asarray(smp.velocity))
            feed.update(plan)
        for v in self.vehicles:
            feed = self.feeds[v.name]
            if v.cooperative:
                times = t + PLAN_STEP_S * np.arange(int(PLAN_HORIZON_S / PLAN_STEP_S) + 1)
                feed.update(Plan(times, v.vehicle.position(times), v.vehicle.velocity_at(times)))
            else:
                st = v.vehicle.state(t)
                feed.update(Plan.constant_velocity(t, st.x[:2], st.x[2:4]))

    def _flush(self, t: float) -> None:
        started = [a.stack.t for a in self.aircraft if a.started and a.outcome is None]
        until = min(started) if started else t
        self.separation.flush(until)
        if self.on_separation is not None:
            self.on_separation(self.separation.windows)

    def _members(self, t: float) -> list[Member]:
        out = []
        for a in self.aircraft:
            if a.started:
                x = a.stack.state.x
                speed = math.hypot(x[2], x[3])
                planned = float(a.reference.sample(t).speed) > 0.05
            else:
                x, speed, planned = (a.stack.start.x, a.stack.start.y), 0.0, False
            out.append(Member(a.name, float(x[0]), float(x[1]), speed, moving_plan=planned and a.started,
                              finished=a.outcome is not None))
        for v in self.vehicles:
            st = v.vehicle.state(t)
            out.append(Member(v.name, float(st.x[0]), float(st.x[1]), math.hypot(st.x[2], st.x[3]), scripted=True,
                              still_for_good=t >= v.vehicle.duration))
        return out

    def _vehicles_until(self, t: float) -> None:
        """Log each ground vehicle's state up to t at VEHICLE_LOG_HZ."""
        for v in self.vehicles:
            while v._next_row <= t + 1e-9 and v._next_row <= self.duration + 1e-9:
                tv = v._next_row
                st = v.vehicle.state(tv)
                if v.on_step is not None:
                    v.on_step(*_vehicle_record(tv, st.x))
                v._next_row = tv + 1.0 / VEHICLE_LOG_HZ


def _predicted_plan(stack: Stack) -> Plan | None:
    """The controller's last predicted trajectory as a Plan on the run's clock (None: it makes none, e.g. PID)."""
    predicted = getattr(stack.controller, "predicted", None)
    got = predicted() if predicted is not None else None
    if got is None:
        return None
    states = got[0]
    return Plan.from_states(stack.t_control + stack.controller.dt * np.arange(len(states)), states)


def _vehicle_record(t: float, x: np.ndarray):
    info = ControlInfo(status="scripted")
    record = StepRecord(t=t, x=x, u=np.zeros(2), p_ref=x[:2].copy(), theta_ref=float(x[4]), h_ref=math.nan,
                        h_obs_min=math.nan, cross_track=0.0, info=info, raw={})
    return record, StepStats(math.nan, math.nan, 0.0)
