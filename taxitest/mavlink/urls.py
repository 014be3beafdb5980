"""MAVLink link strings: what each pymavlink scheme does, and the loopback guard (an allow-list).

pymavlink's mavlink_connection(device) takes a string and decides by its form:
  tcp:HOST:PORT          connects to HOST                      -> a target
  tcpin:HOST:PORT        listens on HOST                       -> a bind
  udpin:HOST:PORT        listens on HOST                       -> a bind
  udp:HOST:PORT          listens on HOST (legacy; input=True)  -> a bind
  udpout:HOST:PORT       sends to HOST                         -> a target
  udpbcast:HOST:PORT     broadcasts to HOST                    -> a target
  wsserver:HOST:PORT     WebSocket server on HOST              -> a bind
  ws:HOST:PORT[:PATH], wss:...   WebSocket client of HOST      -> a target
  mcast:[[GROUP:]PORT]   joins a multicast group on every interface -> always the network
  uds:PATH, unix:PATH    a Unix domain socket                  -> this machine
  /dev/DEVICE[,BAUD]     a serial port (autopilot hardware)    -> this machine
Anything else pymavlink would read as a log file, run as a program (a file with /bin/ in its path or
ending .elf), or bind as bare HOST:PORT UDP; this module refuses all of those. A bind or target is
allowed without --allow-remote only on loopback: a 127.x.x.x address or "localhost". An empty host
or 0.0.0.0 means every interface.
"""

from __future__ import annotations

import ipaddress
import os
import stat
from dataclasses import dataclass

from taxitest.errors import InputError

BIND, TARGET, NETWORK, LOCAL = "bind", "target", "network", "local"
HOST_PORT_SCHEMES = {"tcp": TARGET, "tcpin": BIND, "udpin": BIND, "udp": BIND, "udpout": TARGET,
                     "udpbcast": TARGET, "wsserver": BIND, "ws": TARGET, "wss": TARGET}
SCHEME_LIST = ("tcp:, tcpin:, udp:, udpin:, udpout:, udpbcast:, ws:, wss:, wsserver:, mcast:, uds:, unix:, "
               "/dev/SERIAL[,BAUD]")


@dataclass(frozen=True)
class LinkSpec:
    url: str
    scheme: str  # tcp, tcpin, ..., mcast, uds, serial
    role: str  # bind | target | network | local
    host: str | None = None
    port: int | None = None


def parse_link(url: str) -> LinkSpec:
    """The link string's scheme, role, host and port; anything outside the allow-list is an InputError."""
    scheme, sep, rest = url.partition(":")
    if url.startswith("/dev/"):
        return _serial(url)
    if not sep or scheme not in (*HOST_PORT_SCHEMES, "mcast", "uds", "unix"):
        if os.path.exists(url):
            raise InputError(f"link {url!r}: a file, not a MAVLink link (pymavlink would read it as a log or run "
                             f"it as a program); expected one of {SCHEME_LIST}")
        raise InputError(f"link {url!r}: unknown link; expected one of {SCHEME_LIST}")
    if scheme in ("uds", "unix"):
        if not rest:
            raise InputError(f"link {url!r}: expected {scheme}:PATH of a Unix domain socket")
        return LinkSpec(url, scheme, LOCAL)
    if scheme == "mcast":
        return _multicast(url, rest)
    parts = rest.split(":")
    extra_ok = scheme in ("ws", "wss") and len(parts) == 3  # ws:HOST:PORT:RESOURCE
    if not (len(parts) == 2 or extra_ok) or not _port_ok(parts[1]):
        form = f"{scheme}:HOST:PORT" + ("[:PATH]" if scheme in ("ws", "wss") else "")
        raise InputError(f"link {url!r}: expected {form} with a port 1..65535, e.g. {scheme}:127.0.0.1:4560")
    return LinkSpec(url, scheme, HOST_PORT_SCHEMES[scheme], parts[0], int(parts[1]))


def check_link(url: str, allow_remote: bool) -> LinkSpec:
    """parse_link, then refuse a bind beyond loopback or a remote target unless allow_remote."""
    spec = parse_link(url)
    if allow_remote or spec.role == LOCAL:
        return spec
    hint = "pass --allow-remote to expose it beyond this machine"
    if spec.role == NETWORK:
        raise InputError(f"link {url!r}: multicast joins a group on every network interface, not loopback; {hint}")
    if is_loopback(spec.host):
        return spec
    where = "every interface" if spec.host in ("", "0.0.0.0") else repr(spec.host)
    verb = "listens on" if spec.role == BIND else "talks to"
    raise InputError(f"link {url!r} {verb} {where}, not loopback (127.0.0.1); {hint}")


def is_loopback(host: str | None) -> bool:
    """True for 127.0.0.0/8 literals and "localhost" (no name lookup: other names need --allow-remote)."""
    if host is None:
        return False
    if host.lower() == "localhost":
        return True
    try:
        return ipaddress.IPv4Address(host).is_loopback
    except ValueError:
        return False


def _port_ok(text: str) -> bool:
    return text.isdigit() and 1 <= int(text) <= 65535


def _multicast(url: str, rest: str) -> LinkSpec:
    parts = rest.split(":") if rest else []
    if len(parts) > 2 or (parts and not _port_ok(parts[-1])):
        raise InputError(f"link {url!r}: expected mcast:, mcast:PORT or mcast:GROUP:PORT with a port 1..65535")
    return LinkSpec(url, "mcast", NETWORK, parts[0] if len(parts) == 2 else None, int(parts[-1]) if parts else None)


def _serial(url: str) -> LinkSpec:
    device, _, baud = url.partition(",") if not os.path.exists(url) else (url, "", "")
    if baud and not (baud.isdigit() and int(baud) > 0):
        raise InputError(f"link {url!r}: expected /dev/DEVICE,BAUD with a positive baud rate, e.g. /dev/ttyACM0,57600")
    try:
        mode = os.stat(device).st_mode
    except OSError:
        raise InputError(f"link {url!r}: no such serial device {device}") from None
    if not stat.S_ISCHR(mode):
        raise InputError(f"link {url!r}: {device} is not a serial device (a character device)")
    return LinkSpec(url, "serial", LOCAL)
