"""Client mode: run a Controller in its own process against `taxitest serve` over MAVLink.

The state is rebuilt from what the server sends each plant step: position and velocity from
LOCAL_POSITION_NED (float32 about the airport reference; HIL_STATE_QUATERNION's degE7 and cm/s
are the fallback), heading from the HIL_STATE_QUATERNION quaternion (unwrapped continuously from
the start heading, so θ matches an in-process run), ω = −yawspeed. The controller runs on the
first state at or after each multiple of its dt (zero-order hold, like the in-process runner);
every state is answered with one HIL_ACTUATOR_CONTROLS (armed, lockstep flag set) carrying the
held command in the "force_torque" channel map.

    taxitest hil-client SCENARIO.toml --link tcp:127.0.0.1:4560 [--signing-key FILE] [--set K=V]

(the command lives in taxitest/commands/hil_client.py; `python -m taxitest.mavlink.hil_client` is the
same command). Give it the scenario file and --set overrides the server was given, so both sides build
the same run. With a SigningGuard it signs what it sends and drops what the guard rejects (signing.py).
"""

from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass

import numpy as np

from taxitest.frames import LocalFrame, unwrap_near, yaw_to_theta
from taxitest.interfaces import Controller
from taxitest.mavlink import link
from taxitest.mavlink.channels import FLAG_LOCKSTEP, MODE_FLAG_ARMED, ChannelMap
from taxitest.mavlink.signing import SigningGuard


@dataclass(frozen=True)
class ClientRecord:
    t: float  # simulated time of the state [s]
    x: np.ndarray
    u: np.ndarray


class HilClient:
    """Drives a HilServer with `controller` until the server powers off, closes the link, or is silent
    for idle_timeout [s]."""

    def __init__(self, controller: Controller, conn, *, frame: LocalFrame, channels: ChannelMap,
                 start_theta: float = 0.0, signing: SigningGuard | None = None, idle_timeout: float = 5.0):
        self.controller, self.conn, self.frame, self.channels = controller, conn, frame, channels
        self.idle_timeout = idle_timeout
        self.signing = signing
        self.ml = link.dialect()
        self._encoder = link.encoder(conn.mav.srcSystem, conn.mav.srcComponent)  # conn.mav parses without a key
        if signing is not None:
            signing.sign_with(self._encoder)
        self.records: list[ClientRecord] = []
        self._theta = float(start_theta)
        self._local = None  # latest LOCAL_POSITION_NED
        self._answered_usec = -1
        self._next_control = 0.0
        self._u = np.zeros(2)

    def run(self) -> list[ClientRecord]:
        last_heard = time.monotonic()
        while time.monotonic() - last_heard < self.idle_timeout:
            self.conn.select(0.05)
            if link.peer_closed(self.conn):
                return self.records  # the server went away without its last word
            received, _ = link.receive(self.conn, limit=200, until=self._is_power_off)
            if self.signing is not None:
                received = [msg for msg in received if self.signing.accepts(msg)]
            if received:
                last_heard = time.monotonic()
            for msg in received:
                kind = msg.get_type()
                if kind == "LOCAL_POSITION_NED":
                    self._local = msg
                elif kind == "HIL_STATE_QUATERNION":
                    self._answer(msg)
                elif self._is_power_off(msg):
                    return self.records
        return self.records

    def _is_power_off(self, msg) -> bool:
        """The server's last word: a HEARTBEAT with state POWEROFF."""
        return msg.get_type() == "HEARTBEAT" and msg.system_status == self.ml.MAV_STATE_POWEROFF

    def state_from(self, msg) -> np.ndarray:
        """x = [p_x, p_y, v_x, v_y, θ, ω] from HIL_STATE_QUATERNION (+ the LOCAL_POSITION_NED of the same step)."""
        t_ms = int(round(msg.time_usec / 1000.0)) & 0xFFFFFFFF
        local = self._local
        if local is not None and local.time_boot_ms == t_ms:
            px, py, vx, vy = local.y, local.x, local.vy, local.vx
        else:
            px, py = self.frame.to_local(msg.lat * 1e-7, msg.lon * 1e-7)
            vx, vy = msg.vy / 100.0, msg.vx / 100.0
        w, _, _, z = msg.attitude_quaternion
        self._theta = unwrap_near(yaw_to_theta(2.0 * math.atan2(z, w)), self._theta)
        return np.array([px, py, vx, vy, self._theta, -msg.yawspeed], dtype=float)

    def _answer(self, msg) -> None:
        if msg.time_usec <= self._answered_usec:
            return  # a repeated state (the server waits for its first command): answer once
        self._answered_usec = msg.time_usec
        t = msg.time_usec * 1e-6
        x = self.state_from(msg)
        if t >= self._next_control - 1e-6:
            self._u, _ = self.controller.make_step(t, x)
            self._u = np.asarray(self._u, dtype=float)
            self._next_control += self.controller.dt
        self.records.append(ClientRecord(t, x, self._u.copy()))
        controls = self.channels.encode(self._u)
        out = self.ml.MAVLink_hil_actuator_controls_message(msg.time_usec, controls, MODE_FLAG_ARMED, FLAG_LOCKSTEP)
        self._send(out)

    def _send(self, msg) -> None:
        packet = msg.pack(self._encoder)
        self._encoder.seq = (self._encoder.seq + 1) % 256
        try:
            self.conn.write(packet)
        except OSError:
            pass  # the server went away: the idle timeout ends the run


def main(argv: list[str] | None = None) -> int:
    """`python -m taxitest.mavlink.hil_client ...`: the same as `taxitest hil-client ...`."""
    from taxitest.cli import main as cli_main

    return cli_main(["hil-client", *(sys.argv[1:] if argv is None else argv)])


if __name__ == "__main__":
    raise SystemExit(main())
