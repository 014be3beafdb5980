"""`taxitest serve` + `taxitest hil-client` as separate processes on loopback.

A real scenario file (KLAF, 100 m of runway 10) split over MAVLink in lockstep must drive the same
trajectory as the in-process run; signing through the CLI; the JSBSim plant in actuators mode; the
served log streams and survives Ctrl-C; and bad input giving one line and exit 2.
"""

from __future__ import annotations

import queue
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from mavlink_helpers import free_port

RUNWAY_10_LINE = "[[-1122.8, 174.5], [-1024.3, 157.2]]"  # 100 m of runway 10 at KLAF, local ENU [m]
SPLIT_TOLERANCE_M = 0.01  # split vs in-process position at matching times [m]; measured 4.4e-4 m (float32 link)
SPLIT_TOLERANCE_RAD = 1e-3  # heading; measured 7.6e-7 rad
TIMEOUT_S = 90.0  # bound on any one process of these tests

UNICYCLE_SCENARIO = f"""
name = "klaf_runway10_mpc"
airport = "KLAF"
aircraft = "unicycle"
duration = 40.0

[route]
line = {RUNWAY_10_LINE}
speed = 3.0
stop_at_end = true
decel = 0.3

[model]
force_min = -3.0
force_max = 3.0

[controller]
type = "mpc_cbf"
rate_hz = 10.0
horizon = 20

[plant]
type = "unicycle"
rate_hz = 100.0

[output]
plots = false
"""

C172P_SCENARIO = f"""
name = "klaf_runway10_c172p"
airport = "KLAF"
aircraft = "c172p"
duration = 15.0

[route]
line = {RUNWAY_10_LINE}
speed = 3.0

[controller]
type = "mpc_cbf"

[plant]
type = "jsbsim"
rate_hz = 120.0

[output]
plots = false
"""


def write(tmp_path: Path, name: str, text: str) -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


class Server:
    """`taxitest serve ...` in a subprocess; stderr is collected by a thread so the pipe never fills."""

    def __init__(self, *args: str):
        self.proc = subprocess.Popen([sys.executable, "-m", "taxitest", "serve", *args], stdout=subprocess.PIPE,
                                     stderr=subprocess.PIPE, text=True)
        self.lines: queue.Queue[str] = queue.Queue()
        self.stderr: list[str] = []
        threading.Thread(target=self._collect, daemon=True).start()

    def _collect(self):
        for line in self.proc.stderr:
            self.stderr.append(line)
            self.lines.put(line)

    def wait_ready(self, timeout: float = 30.0) -> None:
        """Block until the server says it listens (it prints that after binding)."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            try:
                if "waiting for commands" in self.lines.get(timeout=0.2):
                    return
            except queue.Empty:
                if self.proc.poll() is not None:
                    break
        self.kill()
        raise AssertionError(f"server not ready: {''.join(self.stderr)}")

    def finish(self, timeout: float = TIMEOUT_S) -> tuple[int, str]:
        try:
            self.proc.wait(timeout)
        except subprocess.TimeoutExpired:
            self.kill()
            raise
        time.sleep(0.05)  # let the collector take the last lines
        return self.proc.returncode, "".join(self.stderr)

    def kill(self):
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait(10)


def client(scenario: Path, port: int, *extra: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "taxitest", "hil-client", str(scenario),
                             "--link", f"tcp:127.0.0.1:{port}", *extra],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def finish(proc: subprocess.Popen, timeout: float = TIMEOUT_S) -> tuple[int, str]:
    try:
        _, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.communicate(timeout=10)
        raise
    return proc.returncode, err


def read_csv(path: Path) -> dict[str, np.ndarray]:
    from taxitest.recorder import read_log

    return {k: np.asarray(v) for k, v in read_log(path).items()}


@pytest.mark.slow
def test_split_run_matches_the_in_process_run(tmp_path):
    from taxitest.experiment import run_scenario
    from taxitest.scenario import load_scenario

    scenario = write(tmp_path, "runway10.toml", UNICYCLE_SCENARIO)
    port = free_port(socket.SOCK_STREAM)
    server = Server(str(scenario), "--link", f"tcpin:127.0.0.1:{port}", "--lockstep", "--wait", "30",
                    "--log", str(tmp_path / "served.csv"))
    server.wait_ready()
    remote_client = client(scenario, port)
    local = run_scenario(load_scenario(scenario), tmp_path / "local", progress=False, plots=False)
    c_code, c_err = finish(remote_client)
    s_code, s_err = server.finish()
    assert s_code == 0 and c_code == 0, s_err + c_err
    assert "finished after 4000 steps; commands 4000, failsafe events 0" in s_err
    assert local.outcome.status == "reached_goal"

    ref, served = read_csv(tmp_path / "local" / "log.csv"), read_csv(tmp_path / "served.csv")
    # log.csv rows are the states at the control times; the server logs the state after each plant step
    rows = np.searchsorted(served["t"], ref["t"][1:] - 1e-6)
    assert np.allclose(served["t"][rows], ref["t"][1:], atol=1e-6)
    gap = np.hypot(served["px"][rows] - ref["x"][1:], served["py"][rows] - ref["y"][1:])
    heading_gap = np.abs(served["theta"][rows] - ref["theta"][1:])
    print(f"split vs in-process over {len(rows)} control steps: position {gap.max():.2g} m, "
          f"heading {heading_gap.max():.2g} rad")
    assert gap.max() < SPLIT_TOLERANCE_M and heading_gap.max() < SPLIT_TOLERANCE_RAD
    assert np.hypot(ref["x"][-1] - ref["x"][0], ref["y"][-1] - ref["y"][0]) > 90.0  # it drove the 100 m
    assert np.all(served["failsafe"] == 0)


def test_signing_through_the_cli_rejects_unsigned_and_accepts_signed(tmp_path):
    scenario = write(tmp_path, "runway10.toml", UNICYCLE_SCENARIO)
    key = tmp_path / "link.key"
    key.write_text("5a" * 32 + "\n")
    quick = ["--set", "controller.type=pid_cbf", "--set", "duration=1"]
    port_a, port_b = free_port(socket.SOCK_STREAM), free_port(socket.SOCK_STREAM)
    guarded = Server(str(scenario), *quick, "--link", f"tcpin:127.0.0.1:{port_a}", "--lockstep",
                     "--signing-key", str(key), "--wait", "5")
    served = Server(str(scenario), *quick, "--link", f"tcpin:127.0.0.1:{port_b}", "--lockstep",
                    "--signing-key", str(key), "--wait", "30")
    guarded.wait_ready()
    served.wait_ready()
    unsigned = client(scenario, port_a, *quick)
    signed = client(scenario, port_b, *quick, "--signing-key", str(key))
    for proc in (unsigned, signed):
        code, err = finish(proc)
        assert code == 0, err
    code_a, err_a = guarded.finish()
    code_b, err_b = served.finish()
    assert code_a == 1 and "no command within wait" in err_a and "commands 0," in err_a
    rejected = int(err_a.split("rejected signatures ")[1].split(",")[0])
    assert rejected >= 1  # the unsigned client's answer to the start state, counted
    assert code_b == 0 and "finished after 100 steps; commands 100," in err_b, err_b
    assert "rejected signatures 0," in err_b


def test_jsbsim_plant_in_actuators_mode_takes_throttle_brakes_and_steering(tmp_path):
    from taxitest.airport import load_airport
    from taxitest.mavlink import link
    from taxitest.mavlink.channels import FLAG_LOCKSTEP, MODE_FLAG_ARMED

    scenario = write(tmp_path, "c172p.toml", C172P_SCENARIO)
    port = free_port(socket.SOCK_STREAM)
    server = Server(str(scenario), "--link", f"tcpin:127.0.0.1:{port}", "--lockstep", "--mode", "actuators",
                    "--wait", "30", "--log", str(tmp_path / "served.csv"))
    server.wait_ready()
    conn = link.open_link(f"tcp:127.0.0.1:{port}", 245, 1)
    ml = link.dialect()
    def power_off(msg) -> bool:
        return msg.get_type() == "HEARTBEAT" and msg.system_status == ml.MAV_STATE_POWEROFF

    states, done, deadline = [], False, time.monotonic() + TIMEOUT_S
    try:
        while not done and time.monotonic() < deadline:
            conn.select(0.05)
            for msg in link.receive(conn, limit=200, until=power_off)[0]:
                if msg.get_type() == "HIL_STATE_QUATERNION":
                    states.append(msg)
                    controls = [0.0] * 16
                    if msg.time_usec < 8_000_000:  # 8 s of half throttle steering right
                        controls[0], controls[3] = 0.5, 0.4
                    elif msg.time_usec < 9_000_000:  # 1 s of half throttle with NaN brakes: the failsafe holds
                        controls[0], controls[1], controls[2] = 0.5, float("nan"), float("nan")
                    else:  # then full brakes
                        controls[1] = controls[2] = 1.0
                    conn.mav.send(ml.MAVLink_hil_actuator_controls_message(msg.time_usec, controls, MODE_FLAG_ARMED,
                                                                           FLAG_LOCKSTEP))
                elif power_off(msg):
                    done = True
    finally:
        conn.close()
    code, err = server.finish()
    assert code == 0 and "finished after 1800 steps" in err, err

    airport = load_airport("KLAF")
    lat, lon = airport.frame.to_geodetic(-1122.8, 174.5)
    first = states[0]
    assert abs(first.lat * 1e-7 - lat) < 1e-4 and abs(first.lon * 1e-7 - lon) < 1e-4  # within ~10 m
    assert abs(first.alt / 1000.0 - airport.elevation_m) < 5.0

    log = read_csv(tmp_path / "served.csv")
    driving, braking = log["t"] < 8.0 - 1e-6, log["t"] > 8.0 + 0.1
    # the positions reached JSBSim as they were sent, not through the force/torque adapter
    assert np.allclose(log["raw_throttle"][driving], 0.5) and np.allclose(log["raw_steer_cmd"][driving], 0.4)
    assert np.allclose(log["raw_brake_left"][driving], 0.0) and np.all(log["failsafe"][driving] == 0)
    assert np.allclose(log["raw_brake_left"][braking], 1.0) and np.allclose(log["raw_throttle"][braking], 0.0)
    nan_brakes = (log["t"] > 8.0 + 1e-6) & (log["t"] < 9.0 - 1e-6)
    assert np.all(log["failsafe"][nan_brakes] == 1) and np.all(log["cmd_brake_left"][nan_brakes] == 1.0)
    assert "invalid 120," in err  # one bad command per plant step of that second, each counted
    speed = np.hypot(log["vx"], log["vy"])
    at_8s = int(np.searchsorted(log["t"], 8.0))
    assert speed[at_8s] > 1.0 and speed[-1] < 0.2 * speed[at_8s]  # it moved, then the brakes stopped it
    assert log["theta"][at_8s] < log["theta"][0] - 0.2  # positive steering turned it right (θ is CCW)


def run_cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "taxitest", *args], capture_output=True, text=True, timeout=60)


@pytest.mark.parametrize("case", ["port out of range", "missing scenario", "bad key file"])
def test_serve_bad_input_is_one_line_and_exit_2(tmp_path, case):
    scenario = write(tmp_path, "runway10.toml", UNICYCLE_SCENARIO)
    short_key = tmp_path / "short.key"
    short_key.write_bytes(b"0123456789")
    args, expected = {
        "port out of range": ([str(scenario), "--link", "tcpin:127.0.0.1:70000"], "port 1..65535"),
        "missing scenario": ([str(tmp_path / "absent.toml"), "--link", "tcpin:127.0.0.1:4560"], "absent.toml"),
        "bad key file": ([str(scenario), "--signing-key", str(short_key)], "expected 32 raw bytes or 64 hex"),
    }[case]
    result = run_cli("serve", *args)
    lines = result.stderr.strip().splitlines()
    assert result.returncode == 2 and len(lines) == 1, result.stderr
    assert lines[0].startswith("taxitest: error:") and expected in lines[0] and "Traceback" not in result.stderr


def test_client_bad_key_file_is_one_line_and_exit_2(tmp_path):
    scenario = write(tmp_path, "runway10.toml", UNICYCLE_SCENARIO)
    result = subprocess.run([sys.executable, "-m", "taxitest.mavlink.hil_client", str(scenario), "--signing-key",
                             str(tmp_path / "nokey")], capture_output=True, text=True, timeout=60)
    lines = result.stderr.strip().splitlines()
    assert result.returncode == 2 and len(lines) == 1 and "cannot read the file" in lines[0], result.stderr


def test_the_hil_client_is_a_documented_subcommand():
    from taxitest.cli import build_parser

    result = run_cli("hil-client", "--help")
    assert result.returncode == 0 and "usage: taxitest hil-client" in result.stdout
    for option in ("--link", "--signing-key", "--set", "--idle-timeout", "--allow-remote"):
        assert option in result.stdout
    assert "hil-client" in build_parser().format_help()
    readme = (Path(__file__).resolve().parents[2] / "README.md").read_text()
    assert "taxitest hil-client" in readme and "taxitest serve" in readme


@pytest.mark.parametrize("value", ["inf", "-inf", "nan", "1e9", "0", "-1", "0.001", "11"])
def test_serve_timeout_is_bounded(tmp_path, capsys, value):
    from taxitest.cli import main as cli_main

    scenario = write(tmp_path, "runway10.toml", UNICYCLE_SCENARIO)
    port = free_port(socket.SOCK_STREAM)
    assert cli_main(["serve", str(scenario), "--link", f"tcpin:127.0.0.1:{port}", f"--timeout={value}",
                     "--wait", "0.2"]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("taxitest: error: --timeout") and "0.01..10 s" in lines[0], lines


def test_serve_log_path_is_checked_before_serving(tmp_path, capsys):
    from taxitest.cli import main as cli_main

    scenario = write(tmp_path, "runway10.toml", UNICYCLE_SCENARIO)
    not_a_folder = write(tmp_path, "file.txt", "")
    port = free_port(socket.SOCK_STREAM)
    assert cli_main(["serve", str(scenario), "--link", f"tcpin:127.0.0.1:{port}", "--wait", "0.5",
                     "--log", str(not_a_folder / "served.csv")]) == 2
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "--log" in lines[0] and "file.txt" in lines[0], err
    assert "waiting for commands" not in err  # refused before it listened


def test_serve_log_streams_and_ctrl_c_keeps_it(tmp_path):
    """Free run fed 20 Hz commands: the log grows while the server runs; Ctrl-C ends it with exit 1 and one
    summary line, and every row in the log is whole and was served before the interrupt."""
    from taxitest.mavlink import link
    from taxitest.mavlink.channels import MODE_FLAG_ARMED

    scenario = write(tmp_path, "runway10.toml", UNICYCLE_SCENARIO)
    log = tmp_path / "served.csv"
    port = free_port()
    server = Server(str(scenario), "--set", "controller.type=pid_cbf", "--link", f"udpin:127.0.0.1:{port}",
                    "--wait", "30", "--log", str(log))
    server.wait_ready()
    conn = link.open_link(f"udpout:127.0.0.1:{port}", 245, 1)
    ml = link.dialect()
    rows_while_running = 0
    try:
        started = time.monotonic()
        while time.monotonic() - started < 20 and rows_while_running < 100:
            conn.mav.send(ml.MAVLink_hil_actuator_controls_message(0, [0.3] + [0.0] * 15, MODE_FLAG_ARMED, 0))
            time.sleep(0.05)
            rows_while_running = max(len(log.read_text().splitlines()) - 1, 0) if log.exists() else 0
        assert server.proc.poll() is None and rows_while_running >= 100  # streamed, not written at the end
        server.proc.send_signal(signal.SIGINT)
        code, err = server.finish(30)
    finally:
        conn.close()
        server.kill()
    after = err.split("waiting for commands\n", 1)[1]
    assert code == 1 and "Traceback" not in err, err
    assert [line for line in after.splitlines() if line.startswith("taxitest serve: interrupted after")], err
    steps = int(after.split("interrupted after ")[1].split(" steps")[0])
    data = read_csv(log)
    text = log.read_text()
    assert text.endswith("\n") and len(data["t"]) == steps >= rows_while_running
    assert np.allclose(np.diff(data["t"]), 0.01) and np.all(data["failsafe"] == 0)
