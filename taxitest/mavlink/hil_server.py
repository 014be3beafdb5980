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
Actuator positions (mode "actuators", MANUAL_CONTROL, the failsafe) drive a plant that takes them
(taxitest.interfaces.ActuatorPlant: JSBSim) directly; force/torque commands hand it back to u (channels.py).
Bad commands: a HIL_ACTUATOR_CONTROLS or MANUAL_CONTROL whose used channels are not finite or out of
range (channels.py) is never applied: it holds the failsafe (counted as `invalid`) until a good one.
Peers (peers.py): several clients may be connected; all receive the state. The controller is the
NEWEST peer to send an accepted (signed, when signing is on) command: a peer that sends its first
command takes over at once, and commands from peers it superseded are ignored (counted as
`superseded`). A silent client, or one that only sends garbage, never becomes the controller and
cannot keep the real one out; a controller that crashes and reconnects is a new peer and takes over.
"""

from __future__ import annotations

import sys
import time
import weakref
from collections import deque
from dataclasses import dataclass, field
from typing import Callable, TextIO

import numpy as np

from taxitest.frames import LocalFrame
from taxitest.interfaces import ActuatorPlant, Actuators, Plant, PlantState, Pose
from taxitest.mavlink import link, messages
from taxitest.mavlink.channels import MODE_FLAG_ARMED, ChannelMap, Command
from taxitest.mavlink.layouts import to_message
from taxitest.mavlink.peers import Peer, PeerLink

IDLE_RESEND_S = 0.1  # how often the start state is repeated while waiting for a first command [s]
COMMAND_TYPES = ("HIL_ACTUATOR_CONTROLS", "MANUAL_CONTROL")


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
    commands: int = 0  # accepted HIL_ACTUATOR_CONTROLS / MANUAL_CONTROL from the controller
    invalid: int = 0  # commands with a non-finite or out-of-range value: each held the failsafe
    stale: int = 0  # lockstep commands older than the current state, dropped
    superseded: int = 0  # commands from a peer a newer controller took over from, ignored
    takeovers: int = 0  # times a newer peer became the controller
    rejected_signature: int = 0  # unsigned or wrongly signed packets refused
    malformed: int = 0  # bytes that did not parse as MAVLink
    failsafe_events: int = 0
    peers_dropped: int = 0  # peers that closed, did not read, or were evicted by newer ones


@dataclass
class ServerResult:
    records: list[ServerRecord] = field(default_factory=list)
    counters: ServerCounters = field(default_factory=ServerCounters)
    status: str = "finished"  # finished | interrupted | plant: ... | no command within wait | io_error: ...


@dataclass(frozen=True)
class BadCommand:
    """A command that must not be applied: why (it holds the failsafe)."""

    reason: str


class HilServer:
    """Runs `plant` from `start` for `duration` [s] over `peer_link` (peers.open_peer_link).

    on_record(record) is called after every plant step (the served log streams from there); an OSError
    from it ends the run with status io_error.
    """

    def __init__(self, plant: Plant, peer_link: PeerLink, *, frame: LocalFrame, elevation_m: float, start: Pose,
                 channels: ChannelMap, duration: float, lockstep: bool = False, timeout: float = 0.5,
                 wait_first: float = 60.0, gps_rate: float = 10.0,
                 on_record: Callable[[ServerRecord], None] | None = None,
                 clock: Callable[[], float] = time.monotonic, say: TextIO = sys.stderr):
        self.plant, self.link, self.frame, self.elevation = plant, peer_link, frame, elevation_m
        self.start, self.channels, self.duration = start, channels, duration
        self.lockstep, self.timeout, self.wait_first = lockstep, timeout, wait_first
        self.gps_rate, self.on_record = gps_rate, on_record
        self.clock, self.say = clock, say
        self.ml = link.dialect()
        self.result = ServerResult()
        self._pending: deque[Command | BadCommand] = deque()  # lockstep: one command per step
        self._held: Command | BadCommand | None = None  # free run: the latest command
        self._last_u: tuple[float, float] | None = None  # the command of the last plant step (hold starts)
        self._direct = isinstance(plant, ActuatorPlant)  # the plant takes actuator positions itself
        self._last_command_wall: float | None = None
        self._failsafe = False
        self._link_lost = False  # the failsafe is for silence (lockstep then steps at wall-clock pace)
        self._controller: Peer | None = None
        self._commanders: weakref.WeakSet[Peer] = weakref.WeakSet()  # every peer that has commanded
        self._state: PlantState | None = None
        self._prev_v = np.zeros(2)
        self._accel = np.zeros(2)

    # -- main loop --------------------------------------------------------------------------------
    def run(self) -> ServerResult:
        self._state = self.plant.reset(self.start)
        self._prev_v = np.asarray(self._state.x[2:4], dtype=float)
        try:
            if not self._wait_for_first_command():
                self.result.status = "no command within wait"
                return self._finish()
            self._serve()
        except KeyboardInterrupt:  # Ctrl-C: stop, tell the peers, keep what was served
            self.result.status = "interrupted"
        return self._finish()

    def _serve(self) -> None:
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
            record = ServerRecord(state.t, state.x.copy(), np.asarray(command.u, float), self._failsafe,
                                  command.actuators, dict(state.raw))
            self.result.records.append(record)
            if self.on_record is not None:
                try:
                    self.on_record(record)
                except OSError as exc:
                    self.result.status = f"io_error: {exc.filename or 'log'}: {exc.strerror or exc}"
                    return
            self._send_state(state)
            if state.status is not None:
                self.result.status = f"plant: {state.status}"
                return

    def _step(self, command: Command) -> PlantState:
        """One plant step holding command: positions straight to a plant that takes them, else u. The stream
        says nothing of the client's control steps (it answers every state with its held command), so a hold
        starts here where the command changes (Plant.begin_hold)."""
        if self._direct:
            self.plant.hold_actuators(command.actuators)
        u = tuple(map(float, command.u))
        if u != self._last_u:
            self.plant.begin_hold()
            self._last_u = u
        return self.plant.step(command.u)

    def _finish(self) -> ServerResult:
        self.link.send(to_message(self.ml, messages.statustext(f"taxitest serve: {self.result.status}")))
        self.link.send(to_message(self.ml, messages.heartbeat(self.ml.MAV_STATE_POWEROFF)))
        self.result.counters.peers_dropped = self.link.dropped
        return self.result

    # -- commands ---------------------------------------------------------------------------------
    def _wait_for_first_command(self) -> bool:
        deadline = self.clock() + self.wait_first
        while self.clock() < deadline:
            self._send_state(self._state)
            end = min(self.clock() + IDLE_RESEND_S, deadline)
            while self.clock() < end:
                self._poll(end - self.clock())
                if self._pending or self._held is not None:
                    return True
        return False

    def _lockstep_command(self) -> Command:
        wait = self.plant.dt if self._link_lost else self.timeout
        deadline = self.clock() + wait
        while not self._pending:
            remaining = deadline - self.clock()
            if remaining <= 0:
                break
            self._poll(remaining)
        if not self._pending:
            return self._lost()
        return self._apply(self._pending.popleft())

    def _free_run_command(self) -> Command:
        self._poll(0.0)
        if self._last_command_wall is None or self.clock() - self._last_command_wall > self.timeout:
            return self._lost()
        return self._apply(self._held)

    def _lost(self) -> Command:
        self._link_lost = True
        return self._failsafe_command(f"link lost: no command for {self.timeout:g} s")

    def _apply(self, command: Command | BadCommand) -> Command:
        self._link_lost = False
        if isinstance(command, BadCommand):
            return self._failsafe_command(f"invalid command: {command.reason}")
        if self._failsafe:
            self._failsafe = False
            print(f"taxitest serve: commands back at t = {self._state.t:.2f} s", file=self.say, flush=True)
        return command

    def _failsafe_command(self, reason: str) -> Command:
        """Idle thrust and full brakes; entering the failsafe is said once and counted."""
        if not self._failsafe:
            self._failsafe = True
            self.result.counters.failsafe_events += 1
            print(f"taxitest serve: {reason}; idle thrust and full brakes (t = {self._state.t:.2f} s)",
                  file=self.say, flush=True)
            failsafe = messages.statustext(f"failsafe: {reason}", self.ml.MAV_SEVERITY_CRITICAL)
            self.link.send(to_message(self.ml, failsafe))
        return self.channels.failsafe(self._state.x)

    def _poll(self, timeout: float) -> None:
        """Wait up to timeout [s] for input, then take every message read."""
        received = self.link.poll(timeout)
        self.result.counters.malformed += received.malformed
        self.result.counters.rejected_signature += received.rejected
        for peer, msg in received.messages:
            self._take(peer, msg)

    def _take(self, peer: Peer, msg) -> None:
        kind = msg.get_type()
        if kind not in COMMAND_TYPES:
            return
        if kind == "MANUAL_CONTROL" and (self.lockstep or msg.target not in (0, self.link.system_id)):
            return
        if peer is not self._controller:
            if peer in self._commanders:  # it was the controller once; a newer one took over
                self.result.counters.superseded += 1
                return
            self._take_over(peer)
        x = self._state.x
        if kind == "HIL_ACTUATOR_CONTROLS":
            if self.lockstep and msg.time_usec < messages.time_usec(self._state.t):
                self.result.counters.stale += 1
                return
            if not msg.mode & MODE_FLAG_ARMED:
                command = self.channels.failsafe(x)  # disarmed: idle and brakes, as asked
            else:
                reason = self.channels.check(msg.controls)
                command = BadCommand(reason) if reason else self.channels.decode(msg.controls, x)
            if self.lockstep:
                self._pending.append(command)
        else:
            reason = self.channels.check_manual(msg.x, msg.r)
            command = BadCommand(reason) if reason else self.channels.manual(msg.x, msg.r, x)
        self._held = command
        if isinstance(command, BadCommand):
            self.result.counters.invalid += 1
        else:
            self.result.counters.commands += 1
        self._last_command_wall = self.clock()

    def _take_over(self, peer: Peer) -> None:
        """peer sent its first command: it is the controller from now on (the newest wins)."""
        previous, self._controller = self._controller, peer
        self._commanders.add(peer)
        self.link.pinned = peer
        self._pending.clear()
        self._held = None
        t = self._state.t
        if previous is None:
            print(f"taxitest serve: controller {peer.name} (t = {t:.2f} s)", file=self.say, flush=True)
            return
        self.result.counters.takeovers += 1
        print(f"taxitest serve: controller {peer.name} took over from {previous.name} (t = {t:.2f} s)",
              file=self.say, flush=True)
        took_over = messages.statustext("a newer controller took over", self.ml.MAV_SEVERITY_WARNING)
        self.link.send(to_message(self.ml, took_over))

    # -- state out ----------------------------------------------------------------------------------
    def _send_state(self, state: PlantState) -> None:
        ml, t = self.ml, state.t
        vs = messages.vehicle_state(t, state.x, self.frame, self.elevation, accel_enu=tuple(self._accel))
        if self._due(t, 1.0):
            status = ml.MAV_STATE_CRITICAL if self._failsafe else ml.MAV_STATE_ACTIVE
            self.link.send(to_message(ml, messages.heartbeat(status)))
        if self._due(t, self.gps_rate):
            self.link.send(messages.hil_gps(ml, vs))
        self.link.send(messages.local_position_ned(ml, t, state.x))
        self.link.send(messages.hil_sensor(ml, vs))
        self.link.send(messages.hil_state_quaternion(ml, vs))

    def _due(self, t: float, hz: float) -> bool:
        """True on the first step of each 1/hz slot of simulated time (and always at t = 0)."""
        if t < 1e-9:
            return True
        dt = self.plant.dt
        return hz > 0 and int((t + 1e-9) * hz) != int((t - dt + 1e-9) * hz)

    def _sleep_until(self, wall: float) -> None:
        while (remaining := wall - self.clock()) > 0:
            self._poll(remaining)
