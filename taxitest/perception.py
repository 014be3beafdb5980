"""What the controller sees: sensors sampling the true state, an estimator, and the hook the runner asks.

    plant (truth) ─► SensorSuite (where a sensor is due) ─► arrivals ─► Ekf | RawHold ─► controller
                                                              commands ─┘

ObservedPlant wraps the plant: after every step it hands the true state (and the command that produced
it) to the Perception, which records the command and samples the sensors that are due. The runner calls
Perception.measure(t, state) at control steps for the state the controller sees; the safety monitor keeps
judging state.x, the truth.
With [sensors] type = "perfect" none of this is built and the runner passes the true state on.
"""

from __future__ import annotations

from collections import deque

import numpy as np

from taxitest.dynamics import ModelParams
from taxitest.estimation import CommandLog, Ekf, RawHold
from taxitest.interfaces import Plant, PlantState, Pose
from taxitest.sensors import SensorSpec, SensorSuite


class Perception:
    """Sensors + estimator for one run. measure(t, state) -> the 6-state the controller is given."""

    def __init__(self, spec: SensorSpec, params: ModelParams, dt: float, seed: int, command_delay_s: float = 0.0):
        self.spec = spec
        self.params = params
        self.dt = float(dt)
        self.seed = int(seed)
        self.command_delay_steps = int(round(command_delay_s / dt))
        self.sensors: SensorSuite | None = None
        self.estimator: Ekf | RawHold | None = None
        self.commands: CommandLog | None = None
        self._in_flight: deque = deque()  # late measurements taken, not yet arrived (sampling = arrival order)
        self._arrived: list = []  # measurements without latency, taken since the last measure() (sampling order)
        self._steps = 0
        self.covariance: np.ndarray | None = None  # the EKF's covariance at the last measure()

    def reset(self, state: PlantState) -> None:
        spec = self.spec
        self.sensors = SensorSuite(spec, self.seed, self.dt)
        self.commands = CommandLog(self.params, self.command_delay_steps)
        self._in_flight.clear()
        self._arrived.clear()
        self._steps = 0
        x0 = np.array(state.x, dtype=float)
        if spec.estimator == "ekf":
            P0 = Ekf.initial_covariance(spec)
            # the filter starts from a first fix: the truth plus a draw of its own initial uncertainty
            rng = np.random.Generator(np.random.PCG64(np.random.SeedSequence([self.seed, 1])))
            start = x0 + rng.standard_normal(6) * np.sqrt(np.diag(P0)[:6])
            self.estimator = Ekf(spec, self.params, self.dt, start, P0, self.commands, t0=state.t)
        else:
            self.estimator = RawHold(x0)
        self._take(state)

    def observe(self, u, state: PlantState) -> None:
        """The plant stepped from the previous state with command u and reached state."""
        self.commands.record(self._steps, u)
        self._steps += 1
        sensors = self.sensors
        if state.t + sensors.slack >= sensors.next_due:  # SensorSuite.sample's own test, without its call
            self._take(state)

    def _take(self, state: PlantState) -> None:
        for m in self.sensors.sample(state.t, state.x):
            (self._arrived if m.arrival == m.stamp else self._in_flight).append(m)

    def measure(self, t: float, state: PlantState) -> np.ndarray:
        """The state the controller sees at time t [s] (state: the truth, used only by the sensors).

        The late measurements that have arrived are handed over first, then those without latency (the
        order the sensors took them in, wherever a late one and one without latency share a stamp)."""
        add = self.estimator.add
        pending = self._in_flight  # only GNSS is late, by one latency: they arrive in the order they were taken
        horizon = t + 1e-6 * self.dt
        while pending and pending[0].arrival <= horizon:
            add(pending.popleft())
        for m in self._arrived:
            add(m)
        self._arrived.clear()
        mean, cov = self.estimator.estimate(t)
        self.covariance = cov
        return np.array(mean[:6], dtype=float)


class ObservedPlant:
    """A Plant whose every state is also shown to a Perception; otherwise it steps the plant it wraps."""

    def __init__(self, plant: Plant, perception: Perception):
        self.plant = plant
        self.perception = perception
        self.dt = plant.dt

    def reset(self, pose: Pose) -> PlantState:
        state = self.plant.reset(pose)
        self.perception.reset(state)
        return state

    def step(self, u) -> PlantState:
        state = self.plant.step(u)
        self.perception.observe(u, state)
        return state

    def begin_hold(self) -> None:
        self.plant.begin_hold()

    def close(self) -> None:
        self.plant.close()
