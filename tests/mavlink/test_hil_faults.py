"""HIL server faults on real loopback sockets: bad channel values, silent and second clients, forged timestamps."""

from __future__ import annotations

import math
import os
import socket
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest

from taxitest.mavlink import link
from taxitest.mavlink.channels import IDLE_FULL_BRAKES, ChannelMap
from taxitest.mavlink.hil_client import HilClient
from taxitest.mavlink.signing import SigningGuard

from mavlink_helpers import (
    HIL_DT,
    HIL_MODEL,
    HIL_START,
    PDController,
    ScriptedClient,
    controls,
    free_port,
    hil_server,
    in_thread,
    klaf_run,
)
from prerequisites import program

STEP_USEC = round(HIL_DT * 1e6)
LOCKSTEP_WAIT_S = 5.0  # lockstep wait for a command: link loss is not what these tests are about (a loaded machine)
NAN, INF = float("nan"), float("inf")
# (channels, valid?) per plant step, repeating; force_torque uses channels 0-1, actuators 0-3
SCRIPTS = {
    "force_torque": [((0.5, 0.1), True), ((NAN, 0.0), False), ((INF, 0.0), False), ((0.5, 0.0), True),
                     ((-INF, 0.0), False), ((1.5, 0.0), False), ((0.2, NAN), False), ((1.0, -1.0), True),
                     ((0.3, 1.01), False)],
    # throttle, brake left, brake right, steering: a NaN brake must never release the brakes
    "actuators": [((1.0, 0.0, 0.0, 0.2), True), ((1.0, NAN, NAN, 0.0), False), ((1.0, 0.0, 0.0, 0.0), True),
                  ((1.0, NAN, 0.0, 0.0), False), ((1.0, 0.0, 0.0, INF), False), ((-0.1, 0.0, 0.0, 0.0), False),
                  ((1.0, 1.5, 0.0, 0.0), False), ((0.5, 0.5, 0.5, -1.0), True), ((1.0, 0.0, 0.0, -1.2), False)],
}


@pytest.mark.parametrize("mode", ["force_torque", "actuators"])
def test_non_finite_and_out_of_range_channels_hold_idle_and_full_brakes(mode):
    script = SCRIPTS[mode]
    port = free_port(socket.SOCK_STREAM)
    server, peer_link = hil_server(f"tcpin:127.0.0.1:{port}", 0.45, mode=mode, timeout=LOCKSTEP_WAIT_S)
    thread, box = in_thread(server)
    client = ScriptedClient(f"tcp:127.0.0.1:{port}", STEP_USEC)
    client.run(lambda k, _: controls(*script[k % len(script)][0]))
    thread.join(10)
    client.close()
    peer_link.close()
    result = box["result"]
    assert result.status == "finished" and len(result.records) == 45
    valid = [script[k % len(script)][1] for k in range(45)]
    channels = ChannelMap(HIL_MODEL, HIL_DT, mode)
    for k, record in enumerate(result.records):
        assert record.failsafe == (not valid[k]), k
        if not valid[k]:  # idle thrust and both brakes full, whatever the bad channel was
            assert record.actuators == IDLE_FULL_BRAKES and record.u[0] <= 0.0, k
        elif mode == "force_torque":
            c = script[k % len(script)][0]
            assert np.allclose(record.u, [c[0] * channels.force_scale, c[1] * channels.torque_scale]), k
        else:
            assert record.actuators.throttle == script[k % len(script)][0][0], k
    entries = sum(1 for k in range(45) if not valid[k] and (k == 0 or valid[k - 1]))
    assert result.counters.invalid == valid.count(False)
    assert result.counters.failsafe_events == entries
    assert result.counters.commands == valid.count(True)


def test_manual_control_out_of_range_holds_the_failsafe():
    """Free run: a ground-station joystick at full throttle, then x = 32767 (out of range): brakes, not throttle."""
    port = free_port()
    server, peer_link = hil_server(f"udpin:127.0.0.1:{port}", 0.8, lockstep=False, timeout=0.5)
    thread, box = in_thread(server)
    conn = link.open_link(f"udpout:127.0.0.1:{port}", 255, 190)
    ml = link.dialect()
    switch = time.monotonic() + 0.3
    while thread.is_alive():
        x = 1000 if time.monotonic() < switch else 32767
        conn.mav.send(ml.MAVLink_manual_control_message(1, x, 0, 0, 0, 0))
        time.sleep(0.01)
    conn.close()
    peer_link.close()
    result = box["result"]
    flags = [r.failsafe for r in result.records]
    first = flags.index(True)
    assert not any(flags[:first]) and all(flags[first:]) and result.counters.failsafe_events == 1
    assert result.records[first - 1].u[0] > 0.0  # it was driving
    assert all(r.actuators == IDLE_FULL_BRAKES for r in result.records[first:])
    assert result.counters.invalid > 0


def _small_receive_buffer_connection(port: int) -> socket.socket:
    s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
    s.connect(("127.0.0.1", port))
    return s


def _drive_with_pd_client(port: int, signing=None) -> HilClient:
    conn = link.open_link(f"tcp:127.0.0.1:{port}", 245, 1)
    client = HilClient(PDController(0.1), conn, frame=klaf_run().frame, channels=ChannelMap(HIL_MODEL, HIL_DT),
                       start_theta=HIL_START.theta, signing=signing, idle_timeout=5.0)
    try:
        client.run()
    finally:
        conn.close()
    return client


def test_a_silent_tcp_client_does_not_lock_the_controller_out():
    """A client that connects first and neither sends nor reads: the real controller is served all the same,
    and the silent one is dropped once its unread state piles up (nobody waits for it)."""
    port = free_port(socket.SOCK_STREAM)
    server, peer_link = hil_server(f"tcpin:127.0.0.1:{port}", 30.0, wait_first=10.0, timeout=LOCKSTEP_WAIT_S)
    thread, box = in_thread(server)
    silent = _small_receive_buffer_connection(port)
    time.sleep(0.3)  # it is connected and being sent the start state before the controller comes
    client = _drive_with_pd_client(port)
    thread.join(20)
    silent.close()
    peer_link.close()
    result = box["result"]
    assert result.status == "finished" and len(result.records) == 3000
    assert result.counters.failsafe_events == 0 and result.counters.commands == 3000
    assert result.counters.peers_dropped >= 1
    assert np.hypot(*result.records[-1].x[:2]) > 50.0 and len(client.records) >= 3000


def test_the_newest_client_takes_over_and_the_old_one_is_ignored():
    port = free_port(socket.SOCK_STREAM)
    server, peer_link = hil_server(f"tcpin:127.0.0.1:{port}", 1.0, timeout=LOCKSTEP_WAIT_S)
    thread, box = in_thread(server)
    first = ScriptedClient(f"tcp:127.0.0.1:{port}", STEP_USEC, sysid=245)
    second = ScriptedClient(f"tcp:127.0.0.1:{port}", STEP_USEC, sysid=246)
    handover = 50  # the second client answers from this step on
    deadline = time.monotonic() + 20
    while thread.is_alive() and time.monotonic() < deadline:
        first.poll(lambda k, _: controls(1.0, 0.0), timeout=0.005)
        second.poll(lambda k, _: controls(-0.5, 0.0) if k >= handover else None, timeout=0.005)
    thread.join(5)
    for c in (first, second):
        c.close()
    peer_link.close()
    result = box["result"]
    u_f = np.array([r.u[0] for r in result.records])
    assert result.status == "finished" and len(u_f) == 100 and result.counters.failsafe_events == 0
    assert np.all(u_f[:handover] == 3.0)  # the first client's 1.0 x S_F
    assert np.all(u_f[handover + 1:] == -1.5)  # then only the second's, though the first kept sending
    # the old client's commands are counted as they are read; the last few may still be in flight when
    # the run ends (a loaded machine), so the count lies between one and what it sent after the takeover
    sent_after = sum(1 for t in first.answered if round(t / STEP_USEC) >= handover)
    assert result.counters.takeovers == 1 and 1 <= result.counters.superseded <= sent_after


def test_a_forged_packet_with_a_huge_timestamp_does_not_lock_out_the_signed_controller():
    """pymavlink stores a packet's timestamp before it checks the signature; here it counts only when right."""
    key = os.urandom(32)
    port = free_port(socket.SOCK_STREAM)
    server, peer_link = hil_server(f"tcpin:127.0.0.1:{port}", 0.5, signing=SigningGuard(key), wait_first=10.0,
                                   timeout=LOCKSTEP_WAIT_S)
    thread, box = in_thread(server)
    forger = link.open_link(f"tcp:127.0.0.1:{port}", 245, 1)  # the client's own system and component
    ml = link.dialect()
    packer = link.encoder(245, 1)
    SigningGuard(os.urandom(32), link_id=1).sign_with(packer)  # the client's link id, a wrong key
    packer.signing.timestamp = 2**48 - 2  # the largest timestamp there is
    forged = ml.MAVLink_hil_actuator_controls_message(0, controls(1.0), 128, 1).pack(packer)
    forger.write(forged)
    time.sleep(0.2)
    _drive_with_pd_client(port, signing=SigningGuard(key, link_id=1))
    thread.join(10)
    forger.close()
    peer_link.close()
    result = box["result"]
    assert result.status == "finished" and result.counters.commands == 50
    assert result.counters.rejected_signature >= 1 and result.counters.failsafe_events == 0



@pytest.mark.slow
def test_a_ground_station_watching_the_server_leaves_the_controller_in_charge(tmp_path):
    """MAVProxy connects first as a ground station (heartbeats, stream requests, no commands); the controller
    that comes after it drives the run, and MAVProxy sees the simulated aircraft all along."""
    mavproxy = program("mavproxy.py")  # the test extra installs it; skips without it, fails under CI
    port = free_port(socket.SOCK_STREAM)
    server, peer_link = hil_server(f"tcpin:127.0.0.1:{port}", 2.0, wait_first=40.0, timeout=LOCKSTEP_WAIT_S)
    thread, box = in_thread(server)
    state = tmp_path / "state"
    state.mkdir()
    proc = subprocess.Popen([str(mavproxy), f"--master=tcp:127.0.0.1:{port}", "--daemon", "--non-interactive",
                             f"--state-basedir={state}"], stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, env=dict(os.environ, HOME=str(tmp_path)), cwd=tmp_path)
    try:
        deadline = time.monotonic() + 30
        while not _heard_from_mavproxy(peer_link) and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.1)
        assert _heard_from_mavproxy(peer_link), "MAVProxy never spoke to the server"
        _drive_with_pd_client(port)
        thread.join(10)
        deadline = time.monotonic() + 10  # MAVProxy writes its tlog as it gets round to it
        while time.monotonic() < deadline and not _last_state_at(state / "mav.tlog", 2.0):
            time.sleep(0.2)
    finally:
        proc.terminate()
        try:
            out = proc.communicate(timeout=10)[0].decode(errors="replace")
        except subprocess.TimeoutExpired:
            proc.kill()
            out = proc.communicate()[0].decode(errors="replace")
    peer_link.close()
    result = box["result"]
    assert result.status == "finished" and len(result.records) == 200, out[-2000:]
    assert result.counters.failsafe_events == 0 and result.counters.commands == 200
    assert result.counters.peers_dropped == 0
    seen = _states_in_tlog(state / "mav.tlog")
    assert len(seen) >= 200, out[-2000:]  # the ground station was served every state too
    assert _last_state_at(state / "mav.tlog", 2.0)


def _last_state_at(path: Path, t: float) -> bool:
    seen = _states_in_tlog(path)
    return bool(seen) and math.isclose(seen[-1].time_usec / 1e6, t, abs_tol=1e-3)


def _heard_from_mavproxy(peer_link) -> bool:
    return any(p.last_heard > 0 and p.parser.total_packets_received > 0 for p in peer_link.peers)


def _states_in_tlog(path: Path) -> list:
    if not path.exists():
        return []
    log = link.mavutil().mavlink_connection(str(path))
    found = []
    while (m := log.recv_match(type="HIL_STATE_QUATERNION")) is not None:
        if m.get_srcSystem() == 1:
            found.append(m)
    return found


@pytest.mark.parametrize("scheme", ["udpin", "tcpin"])
def test_a_second_server_on_the_same_port_is_refused(scheme):
    """Two servers must not share a port (for UDP, SO_REUSEADDR would let both bind and split the commands)."""
    from taxitest.errors import InputError
    from taxitest.mavlink.peers import open_peer_link

    port = free_port(socket.SOCK_DGRAM if scheme == "udpin" else socket.SOCK_STREAM)
    first = open_peer_link(f"{scheme}:127.0.0.1:{port}", 1, 1)
    try:
        with pytest.raises(InputError, match="is another server on that port"):
            open_peer_link(f"{scheme}:127.0.0.1:{port}", 1, 1)
    finally:
        first.close()
