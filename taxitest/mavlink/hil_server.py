"""The plant as a MAVLink simulator (HIL style, PX4 conventions) for an external controller or autopilot.

Each plant step the server sends LOCAL_POSITION_NED (float32 position about the airport
reference), HIL_SENSOR (body FRD specific force incl. gravity, gyro, magnetometer, baro) and
HIL_STATE_QUATERNION (ground truth; it closes the step, clients act on it), HIL_GPS at
`gps_rate` and HEARTBEAT at 1 Hz of simulated time. It takes HIL_ACTUATOR_CONTROLS (see
channels.py for the channel map) and, in free run, MANUAL_CONTROL.

Timing:
  free run  the plant steps at wall-clock pace holding the latest command.
  lockstep  the plant steps once per HIL_ACTUATOR_CONTROLS whose time_usec is not older than the
            state it answers (stale ones are dropped); MANUAL_CONTROL is ignored.
  The simulation starts with the first command; until then the start state is repeated at 10 Hz.
Link loss: no command for longer than `timeout` [s of wall time] -> idle thrust and full brakes,
said once on stderr and flagged per step (ServerRecord.failsafe, HEARTBEAT state CRITICAL).
In lockstep the wait for a command is that timeout; after it the server keeps stepping on its
own at wall-clock pace with the failsafe command, and a fresh command resumes lockstep.
Actuator positions (mode "actuators", MANUAL_CONTROL, the failsafe) drive a plant that has an
`override` attribute (JSBSim) directly; force/torque commands clear the override (see channels.py).
"""

from __future__ import annotations

import sys
import time
from collections import deque
from dataclasses import dataclass, field
from typing import Callable, TextIO

import numpy as np

from taxitest.frames import LocalFrame
from taxitest.interfaces import Plant, PlantState, Pose
from taxitest.mavlink import link, messages
from taxitest.mavlink.channels import MODE_FLAG_ARMED, Actuators, ChannelMap, Command
from taxitest.mavlink.signing import SigningGuard

IDLE_RESEND_S = 0.1  # how often the start state is repeated while waiting for a first command [s]


@dataclass(frozen=True)
class ServerRecord:
    t: float  # simulated time after the step [s]
    x: np.ndarray
    u: np.ndarray  # command held during the step (force/torque, or the equivalent of the actuator positions)
    failsafe: bool
    actuators: Actuators | None = None  # the positions held, when the command gave positions
    raw: dict = field(default_factory=dict)  # the plant's own values after the step (PlantState.raw)


@dataclass
class ServerCounters:
    commands: int = 0  # accepted HIL_ACTUATOR_CONTROLS / MANUAL_CONTROL
    stale: int = 0  # lockstep commands older than the current state, dropped
    rejected_signature: int = 0  # unsigned or wrongly signed packets refused
    malformed: int = 0  # bytes that did not parse as MAVLink
    failsafe_events: int = 0


@dataclass
class ServerResult:
    records: list[ServerRecord] = field(default_factory=list)
    counters: ServerCounters = field(default_factory=ServerCounters)
    status: str = "finished"  # finished | plant: ... | no command within wait


class HilServer:
    """Runs `plant` from `start` for `duration` [s] over the open pymavlink connection `conn`."""

    def __init__(self, plant: Plant, conn, *, frame: LocalFrame, elevation_m: float, start: Pose,
                 channels: ChannelMap, duration: float, lockstep: bool = False, timeout: float = 0.5,
                 wait_first: float = 60.0, signing: SigningGuard | None = None, gps_rate: float = 10.0,
                 clock: Callable[[], float] = time.monotonic, sleep: Callable[[float], None] = time.sleep,
                 say: TextIO = sys.stderr):
        self.plant, self.conn, self.frame, self.elevation = plant, conn, frame, elevation_m
        self.start, self.channels, self.duration = start, channels, duration
        self.lockstep, self.timeout, self.wait_first = lockstep, timeout, wait_first
        self.signing, self.gps_rate = signing, gps_rate
        self.clock, self.sleep, self.say = clock, sleep, say
        self.ml = link.dialect()
        self.result = ServerResult()
        self._pending: deque[Command] = deque()  # lockstep: one command per step
        self._held: Command | None = None  # free run: the latest command
        self._direct = hasattr(plant, "override")  # the plant takes actuator positions itself
        self._last_command_wall: float | None = None
        self._failsafe = False
        self._state: PlantState | None = None
        self._prev_v = np.zeros(2)
        if signing is not None:
            signing.attach(conn)

    # -- main loop --------------------------------------------------------------------------------
    def run(self) -> ServerResult:
        self._state = self.plant.reset(self.start)
        self._prev_v = np.asarray(self._state.x[2:4], dtype=float)
        if not self._wait_for_first_command():
            self.result.status = "no command within wait"
            return self._finish()
        n_steps = int(round(self.duration / self.plant.dt))
        next_wall = self.clock()
        for _ in range(n_steps):
            if self.lockstep:
                command = self._lockstep_command()
            else:
                next_wall += self.plant.dt
                self._sleep_until(next_wall)
                command = self._free_run_command()
            state = self._step(command)
            self._accel = (np.asarray(state.x[2:4], float) - self._prev_v) / self.plant.dt
            self._prev_v = np.asarray(state.x[2:4], dtype=float)
            self._state = state
            self.result.records.append(ServerRecord(state.t, state.x.copy(), np.asarray(command.u, float),
                                                    self._failsafe, command.actuators, dict(state.raw)))
            self._send_state(state)
            if state.status is not None:
                self.result.status = f"plant: {state.status}"
                break
        return self._finish()

    def _step(self, command: Command) -> PlantState:
        """One plant step holding command: positions straight to a plant that takes them, else u."""
        if self._direct:
            self.plant.override = command.actuators.jsbsim() if command.actuators is not None else None
        return self.plant.step(command.u)

    def _finish(self) -> ServerResult:
        link.send(self.conn, messages.statustext(self.ml, f"taxitest serve: {self.result.status}"))
        link.send(self.conn, messages.heartbeat(self.ml, self.ml.MAV_STATE_POWEROFF))
        self._poll(0.0)
        if self.signing is not None:
            self.result.counters.rejected_signature = self.signing.rejected
        return self.result

    # -- commands ---------------------------------------------------------------------------------
    def _wait_for_first_command(self) -> bool:
        deadline = self.clock() + self.wait_first
        self._accel = np.zeros(2)
        while self.clock() < deadline:
            self._send_state(self._state)
            end = min(self.clock() + IDLE_RESEND_S, deadline)
            while self.clock() < end:
                self._poll(end - self.clock())
                if self._pending or self._held is not None:
                    return True
        return False

    def _lockstep_command(self) -> Command:
        wait = self.plant.dt if self._failsafe else self.timeout
        deadline = self.clock() + wait
        while not self._pending:
            remaining = deadline - self.clock()
            if remaining <= 0:
                break
            self._poll(remaining)
        if self._pending:
            self._leave_failsafe()
            return self._pending.popleft()
        self._enter_failsafe()
        return self.channels.failsafe(self._state.x)

    def _free_run_command(self) -> Command:
        self._poll(0.0)
        if self._last_command_wall is None or self.clock() - self._last_command_wall > self.timeout:
            self._enter_failsafe()
            return self.channels.failsafe(self._state.x)
        self._leave_failsafe()
        return self._held

    def _enter_failsafe(self) -> None:
        if not self._failsafe:
            self._failsafe = True
            self.result.counters.failsafe_events += 1
            text = (f"link lost: no command for {self.timeout:g} s, idle thrust and full brakes "
                    f"(t = {self._state.t:.2f} s)")
            print(f"taxitest serve: {text}", file=self.say, flush=True)
            link.send(self.conn, messages.statustext(self.ml, "link lost: idle thrust, full brakes",
                                                     self.ml.MAV_SEVERITY_CRITICAL))

    def _leave_failsafe(self) -> None:
        if self._failsafe:
            self._failsafe = False
            print(f"taxitest serve: link back at t = {self._state.t:.2f} s", file=self.say, flush=True)

    def _poll(self, timeout: float) -> None:
        """Wait up to timeout [s] for input, then take every waiting message."""
        if timeout > 0:
            try:
                self.conn.select(timeout)
            except (OSError, ValueError):
                self.sleep(min(timeout, 0.001))
        received, bad = link.receive(self.conn, limit=200)
        self.result.counters.malformed += bad - self._new_rejections()
        for msg in received:
            self._take(msg)

    def _new_rejections(self) -> int:
        if self.signing is None:
            return 0
        fresh = self.signing.rejected - self.result.counters.rejected_signature
        self.result.counters.rejected_signature = self.signing.rejected
        return fresh

    def _take(self, msg) -> None:
        kind = msg.get_type()
        x = self._state.x
        if kind == "HIL_ACTUATOR_CONTROLS":
            armed = msg.mode & MODE_FLAG_ARMED
            command = self.channels.decode(msg.controls, x) if armed else self.channels.failsafe(x)
            if self.lockstep:
                if msg.time_usec < messages.time_usec(self._state.t):
                    self.result.counters.stale += 1
                    return
                self._pending.append(command)
            self._held = command
        elif kind == "MANUAL_CONTROL" and not self.lockstep:
            if getattr(msg, "target", 0) not in (0, self._system_id()):
                return
            self._held = self.channels.manual(msg.x, msg.r, x)
        else:
            return
        self.result.counters.commands += 1
        self._last_command_wall = self.clock()

    def _system_id(self) -> int:
        return self.conn.mav.srcSystem

    # -- state out ----------------------------------------------------------------------------------
    def _send_state(self, state: PlantState) -> None:
        ml, t = self.ml, state.t
        vs = messages.vehicle_state(t, state.x, self.frame, self.elevation, accel_enu=tuple(self._accel))
        if self._due(t, 1.0):
            status = ml.MAV_STATE_CRITICAL if self._failsafe else ml.MAV_STATE_ACTIVE
            link.send(self.conn, messages.heartbeat(ml, status))
        if self._due(t, self.gps_rate):
            link.send(self.conn, messages.hil_gps(ml, vs))
        link.send(self.conn, messages.local_position_ned(ml, t, state.x))
        link.send(self.conn, messages.hil_sensor(ml, vs))
        link.send(self.conn, messages.hil_state_quaternion(ml, vs))

    def _due(self, t: float, hz: float) -> bool:
        """True on the first step of each 1/hz slot of simulated time (and always at t = 0)."""
        if t < 1e-9:
            return True
        dt = self.plant.dt
        return hz > 0 and int((t + 1e-9) * hz) != int((t - dt + 1e-9) * hz)

    def _sleep_until(self, wall: float) -> None:
        while (remaining := wall - self.clock()) > 0:
            self._poll(remaining)
