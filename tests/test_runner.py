"""The multi-rate loop: hold, safety on every plant step, goal, stop reasons, and a log kept on failure."""

import math

import numpy as np

from taxitest.frames import LocalFrame
from taxitest.interfaces import ControlInfo, PlantState, Pose, RunInfo
from taxitest.obstacles import Obstacle
from taxitest.reference import Reference
from taxitest.runner import Loop
from taxitest.safety_monitor import SafetyMonitor


class ConstantVelocityPlant:
    """Moves east at u[0] m/s; optionally drifts north at drift m/s; fails at fail_at [s]."""

    def __init__(self, dt=0.01, drift=0.0, fail_at=math.inf):
        self.dt, self.drift, self.fail_at = dt, drift, fail_at

    def reset(self, pose: Pose):
        self.t, self.p = 0.0, np.array([pose.x, pose.y])
        return self._state(None)

    def step(self, u):
        self.t += self.dt
        self.p = self.p + self.dt * np.array([u[0], self.drift])
        return self._state("wheels off the ground" if self.t >= self.fail_at else None)

    def begin_hold(self):
        self.holds = getattr(self, "holds", []) + [round(self.t, 9)]

    def _state(self, status):
        return PlantState(self.t, np.array([*self.p, 0.0, 0.0, 0.0, 0.0]), {"probe": 1.0}, status)


class CountingController:
    def __init__(self, dt=0.1, speed=2.0, explode_at=math.inf):
        self.dt, self.speed, self.calls, self.explode_at = dt, speed, [], explode_at

    def make_step(self, t, x):
        if t >= self.explode_at:
            raise RuntimeError("solver exploded")
        self.calls.append(t)
        return np.array([self.speed, 0.0]), ControlInfo(status="ok", solve_ms=1.0)


def _loop(plant, controller, obstacles=(), duration=20.0):
    ref = Reference.straight((0.0, 0.0), (20.0, 0.0), 2.0)
    records = []
    loop = Loop(
        plant=plant, controller=controller, monitor=SafetyMonitor(ref, tuple(obstacles), 8.0),
        start=Pose(0.0, 0.0, 0.0), duration=duration, goal=np.array([20.0, 0.0]), goal_tolerance=0.5,
        info=RunInfo("t", LocalFrame(40.0, -86.0), 180.0, np.array([[0, 0], [20, 0]]), Pose(0, 0, 0)),
        on_step=lambda rec, stats: records.append((rec, stats)), earliest_goal_time=1.0,
    )
    return loop.run(), records


def test_controller_runs_at_its_own_rate_and_goal_is_reached():
    controller = CountingController()
    outcome, records = _loop(ConstantVelocityPlant(), controller)
    assert outcome.status == "reached_goal"
    # 20 m at 2 m/s, goal counted within 0.5 m: t = 9.75 s
    assert abs(outcome.time_to_goal - 9.75) < 0.011
    assert np.allclose(np.diff(controller.calls), 0.1)
    assert len(records) == len(controller.calls)
    assert all(rec.raw["probe"] == 1.0 for rec, _ in records)


def test_safety_is_judged_on_every_plant_step():
    # drifting north at 1 m/s leaves the 8 m corridor after ~8 s (the reference moves with the plant)
    outcome, records = _loop(ConstantVelocityPlant(drift=1.0), CountingController(), duration=9.0)
    assert outcome.status == "timeout"
    h_min = min(stats.h_ref_min for _, stats in records)
    assert h_min < 0
    violation = sum(stats.violation_s for _, stats in records)
    assert abs(violation - 1.0) < 0.03  # from t = 8 s to the end at 9 s


def test_obstacle_barrier_minimum_over_the_hold():
    ob = Obstacle("o", (10.0, 3.0), safe_distance=2.0)
    outcome, records = _loop(ConstantVelocityPlant(), CountingController(), [ob])
    h_obs = min(stats.h_obs_min for _, stats in records)
    assert abs(h_obs - 0.5 * (3.0**2 - 2.0**2)) < 1e-3  # passes 3 m from it


def test_plant_failure_stops_the_run_and_keeps_the_log():
    outcome, records = _loop(ConstantVelocityPlant(fail_at=3.0), CountingController())
    assert outcome.status == "plant_stopped" and "wheels off" in outcome.reason
    assert abs(outcome.stopped_at - 3.0) < 0.011 and len(records) >= 29


def test_controller_exception_is_reported_with_time():
    outcome, records = _loop(ConstantVelocityPlant(), CountingController(explode_at=2.0))
    assert outcome.status == "error" and "solver exploded" in outcome.reason
    assert abs(outcome.stopped_at - 2.0) < 1e-9 and len(records) == 20 and "Traceback" in outcome.traceback


def test_recorder_removes_a_log_left_by_an_earlier_run(tmp_path):
    from taxitest.recorder import CsvRecorder, read_log

    old = tmp_path / "log.csv"
    old.write_text("t,x\n1,2\n")
    CsvRecorder(old).close()
    assert not old.exists()
    old.write_text("")
    assert read_log(old) == {}


class NanPlant(ConstantVelocityPlant):
    """Its state turns NaN at nan_at [s]."""

    def __init__(self, nan_at, **kw):
        super().__init__(**kw)
        self.nan_at = nan_at

    def _state(self, status):
        state = super()._state(status)
        if self.t >= self.nan_at:
            state.x[0] = math.nan
        return state


class NanController(CountingController):
    def make_step(self, t, x):
        u, info = super().make_step(t, x)
        return (np.array([math.nan, 0.0]) if t >= 1.0 else u), info


def test_a_nan_obstacle_barrier_stops_the_run_as_a_violation():
    ob = Obstacle("o", (10.0, 0.0), safe_distance=math.nan)
    outcome, records = _loop(ConstantVelocityPlant(), CountingController(), [ob])
    assert outcome.status == "non_finite" and "barrier" in outcome.reason
    assert outcome.stopped_at < 0.2 and records and records[0][1].violation_s > 0
    assert math.isnan(records[0][1].h_obs_min) and not records[0][1].finite


def test_a_nan_plant_state_stops_the_run_and_counts_as_unsafe():
    outcome, records = _loop(NanPlant(nan_at=2.0), CountingController())
    assert outcome.status == "non_finite" and abs(outcome.stopped_at - 2.0) < 0.011
    last = records[-1][1]
    assert math.isnan(last.h_ref_min) and last.violation_s > 0 and not last.finite


def test_a_nan_command_stops_the_run():
    outcome, records = _loop(ConstantVelocityPlant(), NanController())
    assert outcome.status == "non_finite" and "command" in outcome.reason and abs(outcome.stopped_at - 1.0) < 1e-9
    assert len(records) == 11  # the step that produced it is logged


def test_an_os_error_while_logging_is_io_error_naming_the_file():
    def full_disk(record, stats):
        if record.t >= 1.0:
            raise OSError(28, "No space left on device", "results/x/log.csv")

    ref = Reference.straight((0.0, 0.0), (20.0, 0.0), 2.0)
    loop = Loop(plant=ConstantVelocityPlant(), controller=CountingController(), monitor=SafetyMonitor(ref, (), 8.0),
                start=Pose(0.0, 0.0, 0.0), duration=20.0, goal=np.array([20.0, 0.0]), goal_tolerance=0.5,
                info=RunInfo("t", LocalFrame(40.0, -86.0), 180.0, np.array([[0, 0], [20, 0]]), Pose(0, 0, 0)),
                on_step=full_disk)
    outcome = loop.run()
    assert outcome.status == "io_error" and outcome.reason == "results/x/log.csv: No space left on device"


def test_sigterm_and_ctrl_c_end_the_run_as_interrupted():
    from taxitest.interrupts import Terminated

    for exc, words in ((KeyboardInterrupt(), "interrupted by the user"), (Terminated(), "SIGTERM")):
        class Stopping(CountingController):
            def make_step(self, t, x, exc=exc):
                if t >= 1.0:
                    raise exc
                return super().make_step(t, x)

        outcome, records = _loop(ConstantVelocityPlant(), Stopping())
        assert outcome.status == "interrupted" and words in outcome.reason and len(records) == 10


def test_the_plant_is_told_where_every_hold_starts_even_when_the_command_repeats():
    """The explicit hold-start signal: one begin_hold per control step, before its first plant step, although the
    counting controller commands the same u every time (a hold cannot be told from a change of u)."""
    plant, controller = ConstantVelocityPlant(), CountingController()
    outcome, records = _loop(plant, controller)
    assert outcome.status == "reached_goal"
    assert plant.holds == [round(t, 9) for t in controller.calls]
    assert len({tuple(r.u) for r, _ in records}) == 1
