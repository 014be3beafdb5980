"""The loopback guard is an allow-list over every pymavlink link form, for serve, hil-client and run --mavlink."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
from pathlib import Path

import pytest

from taxitest.cli import main as cli_main
from taxitest.errors import InputError
from taxitest.mavlink.urls import check_link, parse_link

from mavlink_helpers import free_port

# every form pymavlink's mavlink_connection knows, each beyond loopback
REMOTE = [
    "tcp:10.1.2.3:5760",  # connects to another machine
    "tcpin:0.0.0.0:4560",  # listens on every interface
    "tcpin::4560",  # an empty host is every interface too
    "udpin:0.0.0.0:14550",
    "udp:192.168.1.5:14550",  # legacy udp: binds
    "udpout:192.168.1.20:14550",
    "udpbcast:255.255.255.255:14550",
    "wsserver:0.0.0.0:5760",
    "ws:example.org:80",
    "wss:example.org:443:/mav",
    "mcast:",  # joins 239.255.145.50 on every interface
    "mcast:14550",
    "mcast:239.255.145.50:14550",
    "tcp:myhost.example:5760",  # a name other than localhost is not trusted without --allow-remote
]
LOCAL = [
    "tcp:127.0.0.1:5760",
    "tcpin:127.0.0.1:4560",
    "tcpin:localhost:4560",
    "udpin:127.0.0.1:14550",
    "udp:127.0.0.1:14550",
    "udpout:127.0.0.1:14550",
    "udpout:127.0.1.1:14550",  # all of 127/8 is loopback
    "udpbcast:127.255.255.255:14550",
    "wsserver:127.0.0.1:5760",
    "ws:127.0.0.1:80:/mav",
    "uds:/tmp/mav.sock",
    "unix:/tmp/mav.sock",
    "/dev/null",  # a character device: what a serial autopilot is
    "/dev/null,57600",
]
MALFORMED = [
    "tcpin:127.0.0.1:70000",
    "tcpin:127.0.0.1",
    "udpin:127.0.0.1:0",
    "TCP:127.0.0.1:5760",  # pymavlink would bind this as bare HOST:PORT UDP
    "127.0.0.1:14550",  # bare HOST:PORT: refused, say the scheme
    "foo:1:2",
    "mcast:a:b:c",
    "/dev/no-such-device",
    "/dev/ttyUSB0,fast",
    "csv:log.csv",
    "",
]


@pytest.mark.parametrize("url", REMOTE)
def test_remote_links_need_allow_remote(url):
    with pytest.raises(InputError) as err:
        check_link(url, allow_remote=False)
    message = str(err.value)
    assert repr(url) in message and "--allow-remote" in message
    assert check_link(url, allow_remote=True).url == url


@pytest.mark.parametrize("url", LOCAL)
def test_loopback_and_local_links_pass(url):
    assert check_link(url, allow_remote=False).url == url


@pytest.mark.parametrize("url", MALFORMED)
def test_malformed_or_unknown_links_are_refused_even_with_allow_remote(url):
    with pytest.raises(InputError) as err:
        check_link(url, allow_remote=True)
    assert repr(url) in str(err.value)


def test_files_are_refused_and_never_run(tmp_path):
    """pymavlink runs a file whose path holds /bin/ as a program, and reads any other file as a log."""
    marker = tmp_path / "ran"
    program = tmp_path / "bin" / "autopilot"
    program.parent.mkdir()
    program.write_text(f"#!/bin/sh\ntouch {marker}\n")
    program.chmod(0o755)
    tlog = tmp_path / "flight.tlog"
    tlog.write_bytes(b"")
    scenario = tmp_path / "s.toml"
    scenario.write_text('name = "x"\n')
    for url in (str(program), str(tlog)):
        with pytest.raises(InputError, match="a file, not a MAVLink link"):
            parse_link(url)
        assert cli_main(["serve", str(scenario), "--link", url]) == 2
    assert not marker.exists()


def _one_error_line(capsys, url):
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("taxitest: error: link") and repr(url) in err[0], err
    return err[0]


RUN_SCENARIO = """
name = "guard"
airport = "KLAF"
aircraft = "unicycle"
duration = 1.0
[route]
line = [[-1122.8, 174.5], [-1024.3, 157.2]]
speed = 3.0
[controller]
type = "pid_cbf"
[plant]
type = "unicycle"
[output]
plots = false
"""


@pytest.mark.parametrize("url", ["udpin:0.0.0.0:{port}", "tcpin:0.0.0.0:{port}", "mcast:", "wsserver:0.0.0.0:{port}",
                                 "udpout:192.168.1.20:14550"])
def test_every_command_refuses_a_link_beyond_loopback(tmp_path, capsys, url):
    url = url.format(port=free_port(socket.SOCK_STREAM))
    scenario = tmp_path / "guard.toml"
    scenario.write_text(RUN_SCENARIO)
    assert cli_main(["serve", str(scenario), "--link", url]) == 2
    _one_error_line(capsys, url)
    assert cli_main(["hil-client", str(scenario), "--link", url]) == 2
    _one_error_line(capsys, url)
    assert cli_main(["run", str(scenario), "--out", str(tmp_path / "out"), "--mavlink", "udpout:127.0.0.1:14550",
                     "--mavlink", url]) == 2
    line = _one_error_line(capsys, url)
    assert "--allow-remote" in line
    assert not (tmp_path / "out" / "log.csv").exists()  # refused before the run started


def test_run_allows_a_remote_target_with_allow_remote(tmp_path):
    """--allow-remote reaches the sinks: the run streams (to a documentation-only address, TEST-NET-1)."""
    scenario = tmp_path / "guard.toml"
    scenario.write_text(RUN_SCENARIO)
    code = cli_main(["run", str(scenario), "--out", str(tmp_path / "out"), "--allow-remote",
                     "--mavlink", "udpout:192.0.2.1:14550"])
    assert code in (0, 1) and (tmp_path / "out" / "log.csv").exists()


def test_refusal_is_one_line_without_traceback(tmp_path):
    scenario = tmp_path / "guard.toml"
    scenario.write_text(RUN_SCENARIO)
    env = dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parents[2]))
    result = subprocess.run([sys.executable, "-m", "taxitest", "serve", str(scenario), "--link", "mcast:"],
                            capture_output=True, text=True, timeout=60, env=env)
    lines = result.stderr.strip().splitlines()
    assert result.returncode == 2 and len(lines) == 1 and "'mcast:'" in lines[0], result.stderr
