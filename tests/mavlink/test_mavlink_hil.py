"""HIL link: lockstep over MAVLink matches an in-process run; link-loss failsafe; signing; garbage input."""

from __future__ import annotations

import os
import socket
import time

import numpy as np
import pytest

from taxitest.mavlink import link
from taxitest.mavlink.channels import FLAG_LOCKSTEP, MODE_FLAG_ARMED, ChannelMap
from taxitest.mavlink.hil_client import HilClient
from taxitest.mavlink.signing import SigningGuard
from taxitest.plants.unicycle import UnicyclePlant

from mavlink_helpers import HIL_DT, HIL_MODEL, HIL_START, PDController, free_port, hil_server, in_thread, klaf_run

MODEL, START, PLANT_DT = HIL_MODEL, HIL_START, HIL_DT
TOLERANCE_M = 1e-3  # position agreement, in-process vs over MAVLink [m]; measured 2.5e-8 m


def in_process(duration: float) -> np.ndarray:
    """The reference: plant every PLANT_DT, controller every 0.1 s, zero-order hold; states after each step."""
    plant, ctrl = UnicyclePlant(MODEL, dt=PLANT_DT), PDController(0.1)
    state = plant.reset(START)
    every = round(ctrl.dt / PLANT_DT)
    out = []
    for k in range(round(duration / PLANT_DT)):
        if k % every == 0:
            u, _ = ctrl.make_step(state.t, state.x)
        state = plant.step(u)
        out.append(state.x)
    return np.array(out)


def test_lockstep_over_tcp_matches_in_process_run():
    duration = 4.0
    port = free_port(socket.SOCK_STREAM)
    server, sconn = hil_server(f"tcpin:127.0.0.1:{port}", duration)
    thread, box = in_thread(server)
    cconn = link.open_link(f"tcp:127.0.0.1:{port}", 245, 1)
    client = HilClient(PDController(0.1), cconn, frame=klaf_run().frame, channels=ChannelMap(MODEL, PLANT_DT),
                       start_theta=START.theta, idle_timeout=5.0)
    client.run()
    thread.join(10)
    cconn.close()
    sconn.close()
    result = box["result"]
    assert result.status == "finished" and result.counters.failsafe_events == 0
    remote = np.array([r.x for r in result.records])
    local = in_process(duration)
    assert remote.shape == local.shape == (400, 6)
    gap = np.max(np.hypot(*(remote[:, :2] - local[:, :2]).T))
    print(f"lockstep gap {gap:.3g} m")
    assert gap < TOLERANCE_M
    assert np.max(np.abs(remote[:, 4] - local[:, 4])) < 1e-3
    assert np.hypot(*local[-1, :2]) > 5.0  # it really drove somewhere
    # the client rebuilt the state it was sent: float32 positions, same heading
    seen = np.array([r.x for r in client.records[1:]])
    assert np.max(np.abs(seen[:, :2] - remote[:, :2])) < 1e-3


def test_link_loss_brakes_to_a_stop_in_free_run():
    """A client that sends commands for 0.3 s and goes silent: failsafe after the 0.2 s timeout, aircraft stops."""
    port = free_port()
    server, sconn = hil_server(f"udpin:127.0.0.1:{port}", 1.5, lockstep=False, timeout=0.2)
    thread, box = in_thread(server)
    cconn = link.open_link(f"udpout:127.0.0.1:{port}", 245, 1)
    ml = link.dialect()
    controls = ChannelMap(MODEL, PLANT_DT).encode(np.array([3.0, 0.0]))
    last_sent = None
    end = time.monotonic() + 0.3
    while time.monotonic() < end:
        cconn.mav.send(ml.MAVLink_hil_actuator_controls_message(0, controls, MODE_FLAG_ARMED, 0))
        last_sent = time.monotonic()
        time.sleep(0.01)
    thread.join(10)
    cconn.close()
    sconn.close()
    records = box["result"].records
    flags = [r.failsafe for r in records]
    assert box["result"].counters.failsafe_events == 1
    first = flags.index(True)
    assert not any(flags[:first]) and all(flags[first:])
    # simulated time runs with the wall clock in free run: the failsafe came ~timeout after the last command
    assert 0.2 <= records[first].t - 0.3 + 0.05 and records[first].t < 0.3 + 0.2 + 0.25
    x_last = records[-1].x
    assert np.hypot(x_last[2], x_last[3]) < 0.05  # braked to a stop
    assert all(r.u[0] <= 0.0 for r in records[first:])  # idle thrust, brakes only
    assert last_sent is not None


def test_lockstep_failsafe_when_the_client_stops():
    port = free_port()
    server, sconn = hil_server(f"udpin:127.0.0.1:{port}", 0.5, lockstep=True, timeout=0.1)
    thread, box = in_thread(server)
    cconn = link.open_link(f"udpout:127.0.0.1:{port}", 245, 1)
    ml = link.dialect()
    controls = ChannelMap(MODEL, PLANT_DT).encode(np.array([1.0, 0.0]))
    cconn.mav.send(ml.MAVLink_hil_actuator_controls_message(0, controls, MODE_FLAG_ARMED, FLAG_LOCKSTEP))
    thread.join(10)
    cconn.close()
    sconn.close()
    result = box["result"]
    assert [r.failsafe for r in result.records[:2]] == [False, True]
    assert len(result.records) == 50 and result.counters.failsafe_events == 1


def test_signing_rejects_unsigned_and_forged_commands():
    key, wrong = os.urandom(32), os.urandom(32)
    port = free_port()
    guard = SigningGuard(key)
    server, sconn = hil_server(f"udpin:127.0.0.1:{port}", 0.2, lockstep=True, timeout=0.05, signing=guard,
                                wait_first=0.6)
    thread, box = in_thread(server)
    ml = link.dialect()
    controls = ChannelMap(MODEL, PLANT_DT).encode(np.array([3.0, 0.0]))
    unsigned = link.open_link(f"udpout:127.0.0.1:{port}", 245, 1)
    forged = link.open_link(f"udpout:127.0.0.1:{port}", 246, 1)
    forged.setup_signing(wrong, sign_outgoing=True)
    for _ in range(5):
        for conn in (unsigned, forged):
            conn.mav.send(ml.MAVLink_hil_actuator_controls_message(0, controls, MODE_FLAG_ARMED, FLAG_LOCKSTEP))
            conn.mav.send(ml.MAVLink_manual_control_message(1, 1000, 0, 0, 0, 0))
        time.sleep(0.02)
    thread.join(10)
    result = box["result"]
    assert result.status == "no command within wait"  # nothing got through
    assert result.counters.commands == 0 and result.counters.rejected_signature == 20
    # a correctly signed client is accepted
    port2 = free_port()
    server2, sconn2 = hil_server(f"udpin:127.0.0.1:{port2}", 0.05, lockstep=True, timeout=0.5,
                                  signing=SigningGuard(key), wait_first=5.0)
    thread2, box2 = in_thread(server2)
    good = link.open_link(f"udpout:127.0.0.1:{port2}", 247, 1)
    good.setup_signing(key, sign_outgoing=True)
    for _ in range(8):
        good.mav.send(ml.MAVLink_hil_actuator_controls_message(10**7, controls, MODE_FLAG_ARMED, FLAG_LOCKSTEP))
        time.sleep(0.01)
    thread2.join(10)
    assert box2["result"].status == "finished" and box2["result"].counters.commands >= 5
    assert box2["result"].counters.rejected_signature == 0
    for conn in (unsigned, forged, good, sconn, sconn2):
        conn.close()


@pytest.mark.parametrize("transport", ["udp", "tcp"])
def test_random_bytes_do_not_crash_the_server(transport):
    rng = np.random.default_rng(5)
    kind = socket.SOCK_DGRAM if transport == "udp" else socket.SOCK_STREAM
    port = free_port(kind)
    url = f"udpin:127.0.0.1:{port}" if transport == "udp" else f"tcpin:127.0.0.1:{port}"
    server, sconn = hil_server(url, 0.3, lockstep=True, timeout=0.5, wait_first=10.0)
    thread, box = in_thread(server)
    ml = link.dialect()
    garbage = [rng.integers(0, 256, size=int(n), dtype=np.uint8).tobytes() for n in rng.integers(1, 300, size=60)]
    # MAVLink-looking frames with bad CRCs and truncated lengths too
    good = ml.MAVLink_hil_actuator_controls_message(0, [0.1] * 16, MODE_FLAG_ARMED, 1).pack(link.encoder(9, 1))
    garbage += [good[:-2] + b"\x00\x00", good[:10], b"\xfd" * 50, b"\xfe\xff" + bytes(300)]
    if transport == "udp":
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            for chunk in garbage:
                s.sendto(chunk, ("127.0.0.1", port))
    else:
        with socket.create_connection(("127.0.0.1", port)) as s:
            for chunk in garbage:
                s.sendall(chunk)
            time.sleep(0.2)
    time.sleep(0.2)
    assert thread.is_alive()  # still waiting for a real command
    client = link.open_link(url.replace("udpin", "udpout").replace("tcpin", "tcp"), 245, 1)
    c = HilClient(PDController(0.1), client, frame=klaf_run().frame, channels=ChannelMap(MODEL, PLANT_DT),
                  start_theta=START.theta, idle_timeout=3.0)
    if transport == "udp":
        client.mav.send(ml.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3))  # udpin replies to whoever spoke last
    c.run()
    thread.join(10)
    result = box["result"]
    assert result.status == "finished" and len(result.records) == 30
    assert result.counters.malformed > 0
    client.close()
    sconn.close()


@pytest.mark.parametrize("server_scheme, client_scheme, kind", [("udpout", "udpin", socket.SOCK_DGRAM),
                                                                 ("tcp", "tcpin", socket.SOCK_STREAM)])
def test_a_server_that_connects_to_a_listening_controller_signed(server_scheme, client_scheme, kind):
    """serve --link udpout:/tcp: (one pymavlink connection as the one peer), with signing both ways."""
    key = os.urandom(32)
    port = free_port(kind)
    cconn = link.open_link(f"{client_scheme}:127.0.0.1:{port}", 245, 1)  # the controller listens
    server, sconn = hil_server(f"{server_scheme}:127.0.0.1:{port}", 1.0, timeout=5.0, signing=SigningGuard(key))
    thread, box = in_thread(server)
    client = HilClient(PDController(0.1), cconn, frame=klaf_run().frame, channels=ChannelMap(MODEL, PLANT_DT),
                       start_theta=START.theta, signing=SigningGuard(key, link_id=1), idle_timeout=5.0)
    client.run()
    thread.join(10)
    cconn.close()
    sconn.close()
    result = box["result"]
    assert result.status == "finished" and result.counters.commands == 100 and result.counters.failsafe_events == 0
    assert np.max(np.hypot(*(np.array([r.x for r in result.records])[:, :2] - in_process(1.0)[:, :2]).T)) < TOLERANCE_M
