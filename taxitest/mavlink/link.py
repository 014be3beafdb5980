"""Opening pymavlink connections safely: MAVLink 2, bounded non-blocking reads, no crash on bad bytes.

pymavlink is imported here and only here, lazily, after MAVLINK20=1 is put in the environment
(the dialect and protocol version are chosen per process when mavutil is first imported).
"""

from __future__ import annotations

import os
import select
import socket
import struct

from taxitest.errors import InputError

LOOPBACK_HOSTS = ("127.0.0.1", "localhost", "::1")
NETWORK_SCHEMES = ("tcp", "tcpin", "udp", "udpin", "udpout", "udpbcast")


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


def url_host(url: str) -> str | None:
    """The host part of a pymavlink URL such as tcpin:127.0.0.1:4560 (None when it has none)."""
    parts = url.split(":")
    if len(parts) == 3 and parts[0] in NETWORK_SCHEMES:
        return parts[1]
    return None


def check_network_url(url: str) -> None:
    """A network URL must be SCHEME:HOST:PORT with a port 1..65535 (pymavlink's own errors are cryptic)."""
    scheme = url.split(":", 1)[0]
    if scheme not in NETWORK_SCHEMES:
        return
    parts = url.split(":")
    port = parts[2] if len(parts) == 3 else ""
    if not (len(parts) == 3 and parts[1] and port.isdigit() and 1 <= int(port) <= 65535):
        raise InputError(
            f"link {url!r}: expected {scheme}:HOST:PORT with a port 1..65535, e.g. {scheme}:127.0.0.1:4560"
        )


def check_loopback(url: str, allow_remote: bool) -> None:
    """Refuse to listen or send beyond this machine unless the user asked for it."""
    host = url_host(url)
    if host is None or host in LOOPBACK_HOSTS or allow_remote:
        return
    raise InputError(
        f"link {url!r} binds or talks to {host!r}, not loopback; pass --allow-remote to expose the simulator"
    )


def open_link(url: str, system_id: int, component_id: int):
    """A pymavlink connection speaking MAVLink 2; a bad URL or a busy port is an InputError."""
    check_network_url(url)
    mu = mavutil()
    try:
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
