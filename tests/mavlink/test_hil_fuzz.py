"""Seeded fuzzing of the HIL server on real loopback sockets: fuzzed channel values, garbage, floods, forgeries.

What must hold: the server never raises and never stalls; a command is applied only when it is valid
(and signed, when signing is on); everything else holds idle thrust and full brakes.
TAXITEST_FUZZ_SCALE=N (default 1) multiplies the number of cases, for a longer campaign run locally.
"""

from __future__ import annotations

import os
import socket
import threading
import time

import numpy as np
import pytest

from taxitest.mavlink import link
from taxitest.mavlink.channels import IDLE_FULL_BRAKES, MODE_FLAG_ARMED, ChannelMap
from taxitest.mavlink.signing import SigningGuard
from taxitest.plants.unicycle import UnicyclePlant

from mavlink_helpers import HIL_DT, HIL_MODEL, HIL_START, ScriptedClient, controls, free_port, hil_server, in_thread

STEP_USEC = round(HIL_DT * 1e6)
LOCKSTEP_WAIT_S = 5.0  # lockstep wait for a command: link loss is not what these tests are about (a loaded machine)
RANGES = {"force_torque": [(-1.0, 1.0)] * 2, "actuators": [(0.0, 1.0)] * 3 + [(-1.0, 1.0)]}
TOLERANCE = 1e-6  # float32 rounding the channel ranges allow
SCALE = max(int(os.environ.get("TAXITEST_FUZZ_SCALE", "1")), 1)


def fuzzed_value(rng, low: float, high: float) -> float:
    """A float32 channel value: mostly in range, else at or just past the bounds, huge, NaN, inf or denormal."""
    kind = rng.integers(10)
    if kind < 4:
        v = rng.uniform(low, high)
    elif kind == 4:
        v = rng.choice([low, high, -0.0])
    elif kind == 5:
        v = rng.choice([low, high]) + rng.choice([-1, 1]) * 10.0 ** rng.uniform(-7, 0)
    elif kind == 6:
        v = rng.choice([-1, 1]) * 10.0 ** rng.uniform(1, 38)
    elif kind == 7:  # NaNs with random payloads and signs
        v = np.frombuffer(np.uint32(0x7F800001 + rng.integers(0x7FFFFF) | rng.integers(2) << 31).tobytes(),
                          np.float32)[0]
    elif kind == 8:
        v = rng.choice([np.inf, -np.inf])
    else:
        v = np.float32(1e-45) * rng.integers(1, 1000)
    return float(np.float32(v))


def valid(values, mode: str) -> bool:
    """The test's own statement of a usable command (float32 values as sent)."""
    return all(low - TOLERANCE <= v <= high + TOLERANCE for v, (low, high) in zip(values, RANGES[mode]))


@pytest.mark.parametrize("mode", ["force_torque", "actuators"])
def test_fuzzed_channel_values_apply_only_valid_commands(mode):
    rng = np.random.default_rng(8 if mode == "force_torque" else 10)
    n = 300 * SCALE
    script = []
    for _ in range(n):
        used = [fuzzed_value(rng, low, high) for low, high in RANGES[mode]]
        unused = [fuzzed_value(rng, -1.0, 1.0) for _ in range(16 - len(used))]  # never looked at
        script.append((used + unused, bool(rng.random() > 0.1)))  # 10 % disarmed
    port = free_port(socket.SOCK_STREAM)
    server, peer_link = hil_server(f"tcpin:127.0.0.1:{port}", n * HIL_DT, mode=mode, timeout=LOCKSTEP_WAIT_S)
    thread, box = in_thread(server)
    client = ScriptedClient(f"tcp:127.0.0.1:{port}", STEP_USEC)
    ml = client.ml

    def answer(k, time_usec):
        values, armed = script[k % n]
        client.send(ml.MAVLink_hil_actuator_controls_message(time_usec, values, MODE_FLAG_ARMED if armed else 0, 1))
        return None

    client.run(answer, limit=30 * SCALE)
    thread.join(10)
    client.close()
    peer_link.close()
    assert "error" not in box
    result = box["result"]
    assert result.status == "finished" and len(result.records) == n, server.say.getvalue()
    assert result.counters.stale == 0, server.say.getvalue()  # no link-loss step shifted the script
    channels = ChannelMap(HIL_MODEL, HIL_DT, mode)
    bad = 0
    for k, record in enumerate(result.records):
        values, armed = script[k]
        if not armed:  # disarmed is a command: idle and brakes, not a failsafe
            assert not record.failsafe and record.actuators == IDLE_FULL_BRAKES, k
        elif not valid(values, mode):
            bad += 1
            assert record.failsafe and record.actuators == IDLE_FULL_BRAKES and record.u[0] <= 0.0, (k, values[:4])
        else:
            assert not record.failsafe, (k, values[:4], server.say.getvalue())
            assert np.all(np.isfinite(record.u)) and np.all(np.abs(record.u) <= [3.0, 2.0])
            if mode == "force_torque":
                expected = channels.clip(values[0] * channels.force_scale, values[1] * channels.torque_scale)
                assert np.allclose(record.u, expected), k
            else:
                assert record.actuators.brake_left == pytest.approx(np.clip(values[1], 0, 1)), k
    print(f"{mode}: {n} fuzzed commands, {bad} invalid, {sum(1 for _, armed in script if not armed)} disarmed")
    assert result.counters.invalid == bad > 30  # the campaign did try many bad values


def seeds(ml) -> list[bytes]:
    """Well-formed packets to mutate: every command type with INVALID values, and harmless types."""
    packer = link.encoder(77, 1)
    messages = [
        ml.MAVLink_hil_actuator_controls_message(0, controls(float("nan"), 0.5), MODE_FLAG_ARMED, 1),
        ml.MAVLink_hil_actuator_controls_message(0, controls(float("inf"), 0.0), MODE_FLAG_ARMED, 0),
        ml.MAVLink_hil_actuator_controls_message(0, controls(4.0, -7.0), MODE_FLAG_ARMED, 0),
        ml.MAVLink_manual_control_message(1, 32767, 0, 0, -2000, 0),
        ml.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3),
        ml.MAVLink_param_request_list_message(1, 1),
        ml.MAVLink_command_long_message(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0),
    ]
    out = [m.pack(packer) for m in messages]
    out += [m.pack(packer, force_mavlink1=True) for m in messages[4:]]
    return out


def mutant(rng, pool: list[bytes]) -> bytes:
    """One seeded mutation: bit flips, truncation, insertion, splicing, repeated magic bytes or pure noise."""
    data = bytearray(pool[rng.integers(len(pool))])
    op = rng.integers(7)
    if op == 0:
        for _ in range(rng.integers(1, 6)):
            i = rng.integers(len(data))
            data[i] ^= 1 << rng.integers(8)
    elif op == 1:
        data = data[: rng.integers(1, len(data))]
    elif op == 2:
        i = rng.integers(len(data))
        data[i:i] = rng.integers(0, 256, rng.integers(1, 40), dtype=np.uint8).tobytes()
    elif op == 3:
        other = pool[rng.integers(len(pool))]
        data = data[: rng.integers(len(data))] + other[rng.integers(len(other)):]
    elif op == 4:
        data = bytearray(rng.choice([b"\xfd", b"\xfe"]) * int(rng.integers(1, 300)))
    elif op == 5:
        data = bytearray(rng.integers(0, 256, rng.integers(1, 600), dtype=np.uint8).tobytes())
    else:  # a well-formed invalid command, unchanged: valid CRC, bad values
        data = bytearray(pool[rng.integers(4)])
    return bytes(data)


class Flood:
    """Threads that send mutants as fast as they can over many UDP source ports and several TCP connections."""

    def __init__(self, port: int, rng_seed: int, pool: list[bytes], *, udp: bool, tcp_port: int | None = None,
                 budget: int = 4000):
        self.port, self.tcp_port, self.udp = port, tcp_port, udp
        self.pool, self.budget = pool, budget
        self.sent = 0
        self.stop = threading.Event()
        self.threads = [threading.Thread(target=self._udp if udp else self._tcp, args=(rng_seed + i,), daemon=True)
                        for i in range(2)]

    def start(self):
        for t in self.threads:
            t.start()

    def join(self):
        self.stop.set()
        for t in self.threads:
            t.join(10)

    def _udp(self, seed: int) -> None:
        rng = np.random.default_rng(seed)
        socks = [socket.socket(socket.AF_INET, socket.SOCK_DGRAM) for _ in range(6)]  # 12 sources > MAX_PEERS
        try:
            while not self.stop.is_set() and self.sent < self.budget:
                socks[rng.integers(len(socks))].sendto(mutant(rng, self.pool), ("127.0.0.1", self.port))
                self.sent += 1
        finally:
            for s in socks:
                s.close()

    def _tcp(self, seed: int) -> None:
        rng = np.random.default_rng(seed)
        while not self.stop.is_set() and self.sent < self.budget:
            try:
                with socket.create_connection(("127.0.0.1", self.tcp_port), timeout=2) as s:
                    for _ in range(int(rng.integers(20, 200))):
                        if self.stop.is_set():
                            break
                        s.sendall(mutant(rng, self.pool))
                        self.sent += 1
            except OSError:
                time.sleep(0.01)


def test_garbage_and_flooding_never_move_the_aircraft_after_the_controller_stops():
    """Free run, no signing: a controller drives for 0.3 s and goes quiet; from then on a flood of mutants and
    well-formed invalid commands over UDP. Every later step holds idle thrust and full brakes."""
    port = free_port()
    timeout = 0.2
    server, peer_link = hil_server(f"udpin:127.0.0.1:{port}", 1.5 * SCALE, lockstep=False, timeout=timeout)
    thread, box = in_thread(server)
    ml = link.dialect()
    conn = link.open_link(f"udpout:127.0.0.1:{port}", 245, 1)
    good = controls(0.5, 0.0)
    first = time.monotonic()
    while (last := time.monotonic()) < first + 0.3:
        conn.mav.send(ml.MAVLink_hil_actuator_controls_message(0, good, MODE_FLAG_ARMED, 0))
        time.sleep(0.01)
    stopped = last - first  # [s] simulated time runs at wall pace from the first command in free run
    flood = Flood(port, 100, seeds(ml), udp=True, budget=6000 * SCALE)
    flood.start()
    thread.join(20 * SCALE)
    flood.join()
    conn.close()
    peer_link.close()
    assert "error" not in box and not thread.is_alive()
    result = box["result"]
    assert result.status == "finished" and len(result.records) == 150 * SCALE
    for r in result.records:  # nothing but the controller's command or the failsafe was ever applied
        assert (not r.failsafe and r.u[0] == 1.5 and r.u[1] == 0.0) or (r.failsafe and r.actuators == IDLE_FULL_BRAKES)
    driven = [r.t for r in result.records if not r.failsafe]
    assert driven and max(driven) < stopped + timeout + 0.15  # the failsafe came with the timeout, and held
    assert all(r.failsafe for r in result.records if r.t > max(driven))
    assert np.hypot(*result.records[-1].x[2:4]) < 0.05  # braked to a stop
    c = result.counters
    print(f"flood: {flood.sent} datagrams, malformed {c.malformed}, invalid {c.invalid}, "
          f"peers dropped {c.peers_dropped}")
    assert flood.sent > 1000 and c.malformed > 100 and c.invalid > 10


def reference_run(n: int, u_scale: float) -> np.ndarray:
    plant = UnicyclePlant(HIL_MODEL, dt=HIL_DT)
    plant.reset(HIL_START)
    return np.array([plant.step(np.array([u_scale * 3.0, 0.1 * 2.0])).x for _ in range(n)])


def test_a_signed_lockstep_run_is_untouched_by_forgeries_replays_and_floods():
    """Signing on: forged (wrong key), replayed (genuine packets sent again) and mutated packets plus noise
    flood the server over UDP and TCP for the whole run; the run is exactly the run without them."""
    key = os.urandom(32)
    ml = link.dialect()
    port = free_port(socket.SOCK_STREAM)
    n = 200 * SCALE
    server, peer_link = hil_server(f"tcpin:127.0.0.1:{port}", n * HIL_DT, signing=SigningGuard(key),
                                   timeout=LOCKSTEP_WAIT_S)
    thread, box = in_thread(server)
    client = ScriptedClient(f"tcp:127.0.0.1:{port}", STEP_USEC, signing=SigningGuard(key, link_id=1))
    forger = link.encoder(245, 1)
    SigningGuard(os.urandom(32), link_id=1).sign_with(forger)
    forged = [ml.MAVLink_hil_actuator_controls_message(10**9, controls(1.0), MODE_FLAG_ARMED, 1).pack(forger)
              for _ in range(4)]
    pool = seeds(ml) + forged
    flood = Flood(port, 300, pool, udp=False, tcp_port=port, budget=3000 * SCALE)
    replayer = socket.create_connection(("127.0.0.1", port))

    def answer(k, _):
        nonlocal replayer
        if client.last_packet and k % 5 == 0:
            try:
                replayer.sendall(client.last_packet)  # the previous genuine command, again, from another peer
            except OSError:  # evicted for sending nothing but rejected packets: come back
                replayer.close()
                replayer = socket.create_connection(("127.0.0.1", port))
        return controls(0.4, 0.1)

    flood.start()
    client.run(answer, limit=60 * SCALE)
    thread.join(10)
    flood.join()
    replayer.close()
    client.close()
    peer_link.close()
    assert "error" not in box
    result = box["result"]
    assert result.status == "finished" and len(result.records) == n
    assert result.counters.failsafe_events == 0 and result.counters.commands == n
    served = np.array([r.x for r in result.records])
    assert np.max(np.abs(served - reference_run(n, 0.4))) < 1e-4  # float32 channels: 0.4 and 0.1 as sent
    c = result.counters
    print(f"signed: {flood.sent} flood packets, rejected {c.rejected_signature}, malformed {c.malformed}, "
          f"peers dropped {c.peers_dropped}")
    assert c.rejected_signature > 50 and c.malformed > 50 and flood.sent > 500
