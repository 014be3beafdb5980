"""Tiny fixtures for the MAVLink tests: a KLAF run, hand-made step records, a PD controller."""

from __future__ import annotations

import math
import socket

import numpy as np

from taxitest.frames import LocalFrame
from taxitest.interfaces import ControlInfo, Pose, RunInfo, StepRecord

KLAF = (40.412304, -86.936898)
KLAF_ELEVATION = 185.9  # [m MSL]


def free_port(kind: int = socket.SOCK_DGRAM) -> int:
    with socket.socket(socket.AF_INET, kind) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def klaf_run(route_xy=None) -> RunInfo:
    route = np.array([[0.0, 0.0], [100.0, 0.0], [100.0, 80.0]]) if route_xy is None else route_xy
    return RunInfo("klaf-test", LocalFrame(*KLAF), KLAF_ELEVATION, route, Pose(0.0, 0.0, 0.0, 3.0))


def straight_records(n: int = 50, dt: float = 0.1, speed: float = 3.0) -> list[StepRecord]:
    """A run heading east then curving north: x = [px, py, vx, vy, θ, ω]."""
    records = []
    for k in range(n):
        t = k * dt
        theta = 0.02 * t
        x = np.array([speed * t, 0.5 * t * t, speed * math.cos(theta), speed * math.sin(theta), theta, 0.02])
        records.append(StepRecord(t, x, np.array([0.3, 0.0]), x[:2].copy(), theta, 20.0 - t, float("inf") if k % 4 == 0
                                  else 50.0, 0.1 * t, ControlInfo(solve_ms=1.5), {"throttle": 0.4}))
    return records


class PDController:
    """Holds 3 m/s and steers onto the line y = 10 m heading east; runs every dt [s]."""

    def __init__(self, dt: float = 0.1):
        self.dt = dt

    def make_step(self, t: float, x: np.ndarray):
        px, py, vx, vy, th, om = x
        speed = vx * math.cos(th) + vy * math.sin(th)
        u_f = float(np.clip(1.0 * (3.0 - speed) + 0.9, -3.0, 3.0))
        theta_ref = float(np.clip(0.05 * (10.0 - py), -0.6, 0.6))
        err = math.atan2(math.sin(theta_ref - th), math.cos(theta_ref - th))
        u_t = float(np.clip(2.0 * err - 2.5 * om, -2.0, 2.0))
        return np.array([u_f, u_t]), ControlInfo(status="ok")


class ScriptedClient:
    """A lockstep HIL client on a real socket that answers each new state as a script says.

    answer(k, time_usec) -> 16 controls (sent armed, lockstep flag set), or None to stay silent;
    k is the plant step the state closes (time_usec / step_usec). Packets are packed by its own
    encoder (signed when a SigningGuard is given) and written raw, as any MAVLink peer would.
    """

    def __init__(self, url: str, step_usec: int, *, sysid: int = 245, signing=None):
        from taxitest.mavlink import link

        self.ml = link.dialect()
        self.conn = link.open_link(url, sysid, 1)
        self.encoder = link.encoder(sysid, 1)
        if signing is not None:
            signing.sign_with(self.encoder)
        self.step_usec = step_usec
        self.answered: list[int] = []
        self.last_packet = b""  # the bytes of the last packet sent
        self._last = -1

    def send(self, msg) -> None:
        self.last_packet = msg.pack(self.encoder)
        self.conn.write(self.last_packet)
        self.encoder.seq = (self.encoder.seq + 1) % 256

    def poll(self, answer, timeout: float = 0.02) -> bool:
        """Read what waits and answer new states; False once the server powered off."""
        from taxitest.mavlink import link
        from taxitest.mavlink.channels import FLAG_LOCKSTEP, MODE_FLAG_ARMED

        self.conn.select(timeout)
        if link.peer_closed(self.conn):
            return False
        messages, _ = link.receive(self.conn, limit=200)
        for msg in messages:
            kind = msg.get_type()
            if kind == "HEARTBEAT" and msg.system_status == self.ml.MAV_STATE_POWEROFF:
                return False
            if kind == "HIL_STATE_QUATERNION" and msg.time_usec > self._last:
                self._last = msg.time_usec
                controls = answer(round(msg.time_usec / self.step_usec), msg.time_usec)
                if controls is not None:
                    self.send(self.ml.MAVLink_hil_actuator_controls_message(
                        msg.time_usec, controls, MODE_FLAG_ARMED, FLAG_LOCKSTEP))
                    self.answered.append(msg.time_usec)
        return True

    def run(self, answer, limit: float = 10.0) -> None:
        """Answer until the server powers off, for at most limit [s]."""
        import time

        deadline = time.monotonic() + limit
        while time.monotonic() < deadline and self.poll(answer):
            pass

    def close(self) -> None:
        self.conn.close()


HIL_MODEL = None  # set below: the unicycle model of the in-process HIL tests


def hil_server(url: str, duration: float, *, lockstep: bool = True, timeout: float = 0.5, signing=None,
               wait_first: float = 10.0, mode: str = "force_torque"):
    """(HilServer, its PeerLink) on url: the HIL_MODEL unicycle at 100 Hz from HIL_START, at KLAF."""
    import io

    from taxitest.mavlink.channels import ChannelMap
    from taxitest.mavlink.hil_server import HilServer
    from taxitest.mavlink.peers import open_peer_link
    from taxitest.plants.unicycle import UnicyclePlant

    peer_link = open_peer_link(url, 1, 1, signing=signing)
    server = HilServer(UnicyclePlant(HIL_MODEL, dt=HIL_DT), peer_link, frame=klaf_run().frame,
                       elevation_m=KLAF_ELEVATION, start=HIL_START, channels=ChannelMap(HIL_MODEL, HIL_DT, mode),
                       duration=duration, lockstep=lockstep, timeout=timeout, wait_first=wait_first,
                       say=io.StringIO())
    return server, peer_link


def in_thread(server):
    """Run server.run() in a daemon thread: (thread, box); box["result"] holds its ServerResult."""
    import threading

    box = {}

    def target():
        try:
            box["result"] = server.run()
        except BaseException as exc:  # noqa: BLE001 - the test asserts there was none
            box["error"] = exc

    thread = threading.Thread(target=target, daemon=True)
    thread.start()
    return thread, box


def controls(*values: float) -> list[float]:
    """16 HIL_ACTUATOR_CONTROLS channels: the values given, then zeros."""
    return [float(v) for v in values] + [0.0] * (16 - len(values))


def _hil_model():
    from taxitest.dynamics import ModelParams

    return ModelParams(force_min=-3.0, force_max=3.0, torque_min=-2.0, torque_max=2.0)


HIL_MODEL = _hil_model()
HIL_START = Pose(0.0, 0.0, 0.3, 1.0)
HIL_DT = 0.01  # [s]
