"""A server's MAVLink link to several peers at once, so that no peer can lock another out.

pymavlink's tcpin accepts one client and no other while that one stays connected: a client that
connects and says nothing locks the real controller out. PeerLink listens itself on tcpin: and
udpin:/udp: links and serves up to MAX_PEERS peers (TCP connections, or UDP source addresses):
  - each peer has its own parser, so one peer's garbage cannot corrupt another's packets;
  - what is sent goes to every peer; a TCP peer that does not read is dropped once OUTPUT_LIMIT
    bytes wait for it (the others never wait for it);
  - reads are bounded per poll (READ_BYTES per TCP peer, READ_DATAGRAMS per UDP poll), so a flood
    delays the caller by one bounded batch at most;
  - a new peer beyond MAX_PEERS evicts another: first one that sent more bad packets than good,
    then one older than GRACE_S that never sent a good one, then the one heard from least recently;
    never `pinned` (the caller's controller) and never a newcomer still in its grace period, so a
    client that has just connected has GRACE_S to speak. When nobody may go, the newcomer is refused
    (so a flood of fresh connections can keep a new client out, but never the pinned one);
  - with a SigningGuard, every packet is checked by it (signing.py) before the caller sees it.
Who may command is the caller's policy (hil_server.py); this module only says which peer sent what.
Other links (tcp:, udpout:, a serial autopilot, ...) are one pymavlink connection, served as one peer.
"""

from __future__ import annotations

import select
import socket
import time
from dataclasses import dataclass, field
from typing import Callable

from taxitest.errors import InputError
from taxitest.mavlink import link
from taxitest.mavlink.signing import SigningGuard
from taxitest.mavlink.urls import check_link

MAX_PEERS = 8
OUTPUT_LIMIT = 1 << 17  # bytes queued for a TCP peer that does not read, before it is dropped (~4 s of state)
SEND_BUFFER = 1 << 16  # the kernel's send buffer per TCP peer [bytes] (fixed: no autotuning to megabytes)
READ_BYTES = 1 << 14  # read from each TCP peer per poll
READ_DATAGRAMS = 64  # UDP datagrams read per poll
ACCEPTS_PER_POLL = MAX_PEERS
GRACE_S = 1.0  # [s] a new peer cannot be evicted this long, unless it sends garbage


@dataclass(eq=False)
class Peer:
    name: str  # where it is, e.g. "tcp 127.0.0.1:50412"
    parser: object  # its own pymavlink MAVLink parser
    since: float  # [s] on the link's clock: when it connected or was first heard
    last_heard: float = 0.0  # [s] when it last sent anything (0: never)
    good: int = 0  # packets it sent that parsed (and passed signing)
    bad: int = 0  # packets or bytes of it that did not
    sock: socket.socket | None = None  # TCP
    address: tuple | None = None  # UDP
    pending: bytearray = field(default_factory=bytearray)  # TCP bytes not yet taken by the kernel


@dataclass
class Received:
    messages: list = field(default_factory=list)  # (Peer, message) in arrival order
    malformed: int = 0  # bytes that did not parse as MAVLink
    rejected: int = 0  # packets the SigningGuard refused


class PeerLink:
    """The common part: packing once for every peer, parsing per peer, signing checks, eviction."""

    def __init__(self, system_id: int, component_id: int, signing: SigningGuard | None,
                 clock: Callable[[], float] = time.monotonic):
        self.system_id = system_id
        self.signing = signing
        self.clock = clock
        self.encoder = link.encoder(system_id, component_id)
        if signing is not None:
            signing.sign_with(self.encoder)
        self.peers: list[Peer] = []
        self.pinned: Peer | None = None
        self.dropped = 0  # peers dropped (closed, not reading) or evicted

    def send(self, msg) -> None:
        """Pack msg once (sequence number, signature) and send it to every peer."""
        packet = msg.pack(self.encoder)
        self.encoder.seq = (self.encoder.seq + 1) % 256
        for peer in list(self.peers):
            self._write(peer, packet)

    def poll(self, timeout: float) -> Received:
        """Wait up to timeout [s] for input, then read a bounded batch of what is waiting."""
        out = Received()
        self._read(self._wait(max(timeout, 0.0)), out)
        return out

    def close(self) -> None:
        for peer in list(self.peers):
            self._drop(peer, count=False)

    # -- for the transports ----------------------------------------------------------------------
    def _new_parser(self):
        parser = link.dialect().MAVLink(None, srcSystem=self.system_id)
        parser.robust_parsing = True
        return parser

    def _add(self, peer: Peer) -> Peer | None:
        """Add peer, evicting another when full (see the module's rule); None when peer was refused."""
        while len(self.peers) >= MAX_PEERS:
            now = self.clock()
            candidates = [p for p in self.peers
                          if p is not self.pinned and (p.bad > p.good or now - p.since >= GRACE_S)]
            if not candidates:
                self._drop(peer)
                self.dropped += 1
                return None
            self._drop(min(candidates, key=lambda p: (p.bad <= p.good, p.good > 0, p.last_heard)))
        self.peers.append(peer)
        return peer

    def _drop(self, peer: Peer, count: bool = True) -> None:
        if peer in self.peers:
            self.peers.remove(peer)
            self.dropped += count
        if peer is self.pinned:
            self.pinned = None
        if peer.sock is not None:
            try:
                peer.sock.close()
            except OSError:
                pass

    def _parse(self, peer: Peer, data: bytes, out: Received) -> None:
        peer.last_heard = self.clock()
        try:
            messages = peer.parser.parse_buffer(data) or []
        except Exception:  # noqa: BLE001 - pymavlink's corners (struct.error, IndexError, ...) on garbage
            out.malformed += 1
            peer.bad += 1
            peer.parser = self._new_parser()
            return
        for msg in messages:
            if msg.get_type() == "BAD_DATA":
                out.malformed += 1
                peer.bad += 1
            elif self.signing is not None and not self.signing.accepts(msg):
                out.rejected += 1
                peer.bad += 1
            else:
                peer.good += 1
                out.messages.append((peer, msg))

    def _wait(self, timeout: float) -> list:
        raise NotImplementedError

    def _read(self, readable: list, out: Received) -> None:
        raise NotImplementedError

    def _write(self, peer: Peer, packet: bytes) -> None:
        raise NotImplementedError


class TcpPeerLink(PeerLink):
    """tcpin:HOST:PORT: accepts every client (up to MAX_PEERS at once)."""

    def __init__(self, host: str, port: int, system_id: int, component_id: int, signing=None, **kw):
        super().__init__(system_id, component_id, signing, **kw)
        self.listener = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        self.listener.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            self.listener.bind((host, port))
            self.listener.listen(MAX_PEERS)
        except OSError:
            self.listener.close()
            raise
        self.listener.setblocking(False)

    def close(self) -> None:
        for peer in list(self.peers):
            self._flush(peer)
            _close_gently(peer.sock)
        super().close()
        self.listener.close()

    def _wait(self, timeout: float) -> list:
        socks = [self.listener, *(p.sock for p in self.peers)]
        try:
            return select.select(socks, [], [], timeout)[0]
        except (OSError, ValueError):
            return socks

    def _read(self, readable: list, out: Received) -> None:
        if self.listener in readable:
            self._accept()
        for peer in list(self.peers):
            self._flush(peer)
            if peer.sock not in readable or peer not in self.peers:
                continue
            try:
                data = peer.sock.recv(READ_BYTES)
            except BlockingIOError:
                continue
            except OSError:
                data = b""
            if not data:  # the peer closed its side
                self._drop(peer)
                continue
            self._parse(peer, data, out)

    def _accept(self) -> None:
        for _ in range(ACCEPTS_PER_POLL):
            try:
                sock, address = self.listener.accept()
            except (BlockingIOError, InterruptedError):
                return
            except OSError:  # e.g. too many open files: try again on the next poll
                return
            sock.setblocking(False)
            sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, SEND_BUFFER)
            self._add(Peer(f"tcp {address[0]}:{address[1]}", self._new_parser(), self.clock(), sock=sock))  # or refused

    def _write(self, peer: Peer, packet: bytes) -> None:
        peer.pending += packet
        self._flush(peer)

    def _flush(self, peer: Peer) -> None:
        if not peer.pending or peer not in self.peers:
            return
        try:
            sent = peer.sock.send(peer.pending)
        except (BlockingIOError, InterruptedError):
            sent = 0
        except OSError:
            self._drop(peer)
            return
        del peer.pending[:sent]
        if len(peer.pending) > OUTPUT_LIMIT:
            self._drop(peer)  # it does not read: the others must not wait for it


class UdpPeerLink(PeerLink):
    """udpin:HOST:PORT (and udp:): every source address heard is a peer (up to MAX_PEERS)."""

    def __init__(self, host: str, port: int, system_id: int, component_id: int, signing=None, **kw):
        super().__init__(system_id, component_id, signing, **kw)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)  # no SO_REUSEADDR: a second server
        try:  # on the port must fail, not share the commands with this one
            self.sock.bind((host, port))
        except OSError:
            self.sock.close()
            raise
        self.sock.setblocking(False)
        self._by_address: dict[tuple, Peer] = {}

    def close(self) -> None:
        super().close()
        self.sock.close()

    def _drop(self, peer: Peer, count: bool = True) -> None:
        super()._drop(peer, count)
        self._by_address.pop(peer.address, None)

    def _wait(self, timeout: float) -> list:
        try:
            return select.select([self.sock], [], [], timeout)[0]
        except (OSError, ValueError):
            return [self.sock]

    def _read(self, readable: list, out: Received) -> None:
        if not readable:
            return
        for _ in range(READ_DATAGRAMS):
            try:
                data, address = self.sock.recvfrom(65535)
            except (BlockingIOError, InterruptedError):
                return
            except OSError:  # an ICMP error reported for an earlier send: not this datagram's fault
                continue
            peer = self._by_address.get(address)
            if peer is None:
                peer = self._add(Peer(f"udp {address[0]}:{address[1]}", self._new_parser(), self.clock(),
                                      address=address))
                if peer is None:
                    continue  # refused: every slot is taken by peers that may not be evicted yet
                self._by_address[address] = peer
            self._parse(peer, data, out)

    def _write(self, peer: Peer, packet: bytes) -> None:
        try:
            self.sock.sendto(packet, peer.address)
        except OSError:
            pass  # a full socket buffer or a vanished peer: a state stream goes on


class SinglePeerLink(PeerLink):
    """Any other link pymavlink opens (tcp:, udpout:, a serial port, ...): one peer, pymavlink's connection."""

    def __init__(self, conn, system_id: int, component_id: int, signing=None, **kw):
        super().__init__(system_id, component_id, signing, **kw)
        self.conn = conn
        self.peers.append(Peer(f"link {conn.address}", conn.mav, self.clock()))

    def close(self) -> None:
        super().close()
        self.conn.close()

    def _wait(self, timeout: float) -> list:
        if timeout > 0:
            try:
                self.conn.select(timeout)
            except (OSError, ValueError):
                time.sleep(min(timeout, 0.001))
        return []

    def _read(self, readable: list, out: Received) -> None:
        messages, bad = link.receive(self.conn, limit=200)
        out.malformed += bad
        peer = self.peers[0] if self.peers else None
        for msg in messages:
            if self.signing is not None and not self.signing.accepts(msg):
                out.rejected += 1
            elif peer is not None:
                peer.last_heard = self.clock()
                out.messages.append((peer, msg))

    def _write(self, peer: Peer, packet: bytes) -> None:
        try:
            self.conn.write(packet)
        except OSError:
            pass


def _close_gently(sock: socket.socket) -> None:
    """Read away what the peer sent and end our side with FIN: closing with unread input would send RST,
    and the peer could lose the last packets we sent (the POWEROFF heartbeat)."""
    try:
        for _ in range(64):  # bounded: a flooding peer gets RST after all
            if not sock.recv(READ_BYTES):
                break
    except OSError:
        pass
    try:
        sock.shutdown(socket.SHUT_WR)
    except OSError:
        pass


def open_peer_link(url: str, system_id: int, component_id: int, *, signing: SigningGuard | None = None,
                   allow_remote: bool = False) -> PeerLink:
    """The server end of `url`: PeerLink for tcpin:/udpin:/udp:, else the pymavlink connection as one peer.
    The loopback guard applies (urls.check_link); a busy port is an InputError."""
    spec = check_link(url, allow_remote)
    kinds = {"tcpin": TcpPeerLink, "udpin": UdpPeerLink, "udp": UdpPeerLink}
    if spec.scheme not in kinds:
        conn = link.open_link(url, system_id, component_id, allow_remote=allow_remote)
        return SinglePeerLink(conn, system_id, component_id, signing)
    try:
        return kinds[spec.scheme](spec.host, spec.port, system_id, component_id, signing)
    except OSError as exc:
        hint = "; is another server on that port?" if exc.errno == 98 else ""
        raise InputError(f"cannot open MAVLink link {url!r}: {exc.strerror or exc}{hint}") from None
