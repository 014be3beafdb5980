"""Client mode: run a Controller in its own process against `taxitest serve` over MAVLink.

The state is rebuilt from what the server sends each plant step: position and velocity from
LOCAL_POSITION_NED (float32 about the airport reference; HIL_STATE_QUATERNION's degE7 and cm/s
are the fallback), heading from the HIL_STATE_QUATERNION quaternion (unwrapped continuously from
the start heading, so θ matches an in-process run), ω = −yawspeed. The controller runs on the
first state at or after each multiple of its dt (zero-order hold, like the in-process runner);
every state is answered with one HIL_ACTUATOR_CONTROLS (armed, lockstep flag set) carrying the
held command in the "force_torque" channel map.

    python -m taxitest.mavlink.hil_client SCENARIO.toml --link tcp:127.0.0.1:4560 [--signing-key FILE] [--set K=V]

Give it the scenario file and --set overrides the server was given, so both sides build the same run.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from dataclasses import dataclass

import numpy as np

from taxitest.frames import LocalFrame, wrap_angle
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
    """Drives a HilServer with `controller` until the server powers off or is silent for idle_timeout [s]."""

    def __init__(self, controller: Controller, conn, *, frame: LocalFrame, channels: ChannelMap,
                 start_theta: float = 0.0, signing: SigningGuard | None = None, idle_timeout: float = 5.0):
        self.controller, self.conn, self.frame, self.channels = controller, conn, frame, channels
        self.idle_timeout = idle_timeout
        self.ml = link.dialect()
        self.records: list[ClientRecord] = []
        self._theta = float(start_theta)
        self._local = None  # latest LOCAL_POSITION_NED
        self._answered_usec = -1
        self._next_control = 0.0
        self._u = np.zeros(2)
        if signing is not None:
            signing.attach(conn)

    def run(self) -> list[ClientRecord]:
        last_heard = time.monotonic()
        while time.monotonic() - last_heard < self.idle_timeout:
            self.conn.select(0.05)
            received, _ = link.receive(self.conn, limit=200, until=self._is_power_off)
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
        psi = 2.0 * math.atan2(z, w)
        theta = math.pi / 2.0 - psi
        self._theta += wrap_angle(theta - self._theta)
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
        link.send(self.conn, out)


def main(argv: list[str] | None = None) -> int:
    """Build the scenario's controller and drive a running `taxitest serve` with it."""
    from taxitest.errors import EXIT_BAD_INPUT, InputError
    from taxitest.mavlink.signing import read_key
    from taxitest.scenario import load_scenario
    from taxitest.scenario.build import build_controller, build_parts

    parser = argparse.ArgumentParser(prog="python -m taxitest.mavlink.hil_client", description=__doc__.splitlines()[0])
    parser.add_argument("scenario", help="the scenario file the server runs")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                        help="override a scenario value, as given to the server (repeatable)")
    parser.add_argument("--link", default="tcp:127.0.0.1:4560", help="the server's pymavlink URL")
    parser.add_argument("--signing-key", metavar="FILE", help="32-byte MAVLink 2 signing key")
    parser.add_argument("--sysid", type=int, default=245, help="this client's MAVLink system id (default 245)")
    parser.add_argument("--idle-timeout", type=float, default=5.0, metavar="S",
                        help="stop when the server is silent this long [s] (default 5)")
    args = parser.parse_args(argv)
    try:
        if not 1 <= args.sysid <= 255:
            raise InputError(f"--sysid {args.sysid}: expected 1..255")
        if not args.idle_timeout > 0:
            raise InputError(f"--idle-timeout {args.idle_timeout}: expected a positive number of seconds")
        signing = SigningGuard(read_key(args.signing_key), link_id=1) if args.signing_key else None
        parts = build_parts(load_scenario(args.scenario, args.overrides))
        controller = build_controller(parts)
        conn = link.open_link(args.link, args.sysid, 1)
    except InputError as exc:
        print(f"hil_client: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    channels = ChannelMap(parts.aircraft.model, dt=1.0 / parts.scenario.plant.rate_hz)
    client = HilClient(controller, conn, frame=parts.info.frame, channels=channels,
                       start_theta=parts.start.theta, signing=signing, idle_timeout=args.idle_timeout)
    try:
        records = client.run()
    except KeyboardInterrupt:
        print("hil_client: interrupted", file=sys.stderr)
        return 130
    finally:
        conn.close()
    print(f"hil_client: {len(records)} steps answered", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
