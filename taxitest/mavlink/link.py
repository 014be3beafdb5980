"""Opening pymavlink connections safely: MAVLink 2, bounded non-blocking reads, no crash on bad bytes.

pymavlink is imported here and only here, lazily, after MAVLINK20=1 is put in the environment
(the dialect and protocol version are chosen per process when mavutil is first imported).
"""

from __future__ import annotations

import contextlib
import io
import os
import select
import socket
import struct

from taxitest.errors import InputError
from taxitest.mavlink.urls import check_link


def mavutil():
    """The pymavlink mavutil module, imported with MAVLink 2 enabled."""
    if os.environ.get("MAVLINK20") != "1":
        os.environ["MAVLINK20"] = "1"
    from pymavlink import mavutil as module

    if module.mavlink.WIRE_PROTOCOL_VERSION != "2.0":
        # imported earlier in this process without MAVLINK20: load the MAVLink 2 build of the dialect
        module.set_dialect(module.current_dialect)
    return module


def dialect():
    """The generated dialect module (message classes and enums) that mavutil uses."""
    return mavutil().mavlink


def encoder(system_id: int, component_id: int):
    """A MAVLink 2 packer with no transport: msg.pack(encoder) -> bytes (for tlogs and tests)."""
    ml = dialect()
    mav = ml.MAVLink(None, srcSystem=system_id, srcComponent=component_id)
    mav.WIRE_PROTOCOL_VERSION = "2.0"
    return mav


def open_link(url: str, system_id: int, component_id: int, *, allow_remote: bool = False):
    """A pymavlink connection speaking MAVLink 2. A link outside the allow-list of urls.py, one beyond
    loopback without allow_remote, a busy port or a missing device is an InputError."""
    check_link(url, allow_remote)
    mu = mavutil()
    try:
        with contextlib.redirect_stdout(io.StringIO()):  # pymavlink prints each failed tcp: retry
            conn = mu.mavlink_connection(
                url, source_system=system_id, source_component=component_id, robust_parsing=True, autoreconnect=False
            )
    except OSError as exc:
        hint = {98: "; is another server on that port?", 111: "; is the server running?"}.get(exc.errno, "")
        raise InputError(f"cannot open MAVLink link {url!r}: {exc.strerror or exc}{hint}") from None
    except Exception as exc:  # pyserial/bare exceptions for unknown URL schemes
        raise InputError(f"cannot open MAVLink link {url!r}: {exc}") from None
    conn.mav.WIRE_PROTOCOL_VERSION = "2.0"
    return conn


def receive(conn, limit: int = 100, until=None) -> tuple[list, int]:
    """Read what is waiting without blocking: (decoded messages, count of malformed/rejected packets).

    Never raises on garbage: pymavlink's parse errors, struct errors and socket errors count as bad.
    until(msg) -> True stops reading after msg (e.g. the peer's last word, before its socket closes).
    """
    mu = mavutil()
    messages, bad = [], 0
    if not _readable(conn):
        return messages, bad
    for _ in range(limit):
        try:
            msg = conn.recv_msg()
        except (mu.mavlink.MAVError, struct.error, ValueError, IndexError, TypeError, OSError):
            bad += 1
            continue
        if msg is None:
            _drop_closed_tcp_client(conn)
            break
        if msg.get_type() == "BAD_DATA":
            bad += 1
            continue
        messages.append(msg)
        if until is not None and until(msg):
            break
    return messages, bad


def _readable(conn) -> bool:
    """True unless a zero-timeout select says the socket has nothing (cheaper than a parse attempt)."""
    if getattr(conn.mav, "buf_len", lambda: 0)() > 0:
        return True  # bytes already buffered may hold a packet
    fd = getattr(conn, "fd", None)
    if not isinstance(fd, int) or fd < 0:
        return True
    try:
        ready, _, _ = select.select([fd], [], [], 0)
    except (OSError, ValueError):
        return True
    return bool(ready)


def send(conn, msg) -> bool:
    """Send one message; a vanished peer or a full socket is not an error for a stream."""
    try:
        conn.mav.send(msg)
    except OSError:
        return False
    return True


def peer_closed(conn) -> bool:
    """True when conn is a TCP client link (tcp:) whose server has closed it. pymavlink would print
    "EOF on TCP socket" on every read from then on, and select() would never wait again."""
    port = getattr(conn, "port", None)
    if not isinstance(port, socket.socket) or hasattr(conn, "listen") or port.type != socket.SOCK_STREAM:
        return False
    try:
        return port.recv(1, socket.MSG_PEEK | socket.MSG_DONTWAIT) == b""
    except BlockingIOError:
        return False
    except OSError:
        return True


def _drop_closed_tcp_client(conn) -> None:
    """pymavlink's tcpin keeps a closed client socket forever; forget it so a new client can connect."""
    port = getattr(conn, "port", None)
    if not isinstance(port, socket.socket) or not hasattr(conn, "listen"):
        return
    try:
        data = port.recv(1, socket.MSG_PEEK)
    except BlockingIOError:
        return
    except OSError:
        data = b""
    if data == b"":
        port.close()
        conn.port = None
        conn.fd = conn.listen.fileno()
