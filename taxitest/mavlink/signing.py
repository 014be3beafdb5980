"""MAVLink 2 signing for the HIL link: key files, signing what we send, and checking what we receive.

Incoming packets are parsed WITHOUT a key and checked here, because pymavlink's own check has two
pitfalls: it asks allow_unsigned_callback about packets whose signature is wrong (so accepting a type
there accepts forgeries of it), and it stores a packet's timestamp before checking its signature, so
one forged packet with a huge timestamp makes every later genuine packet of that stream "old" (a
lock-out). Here a timestamp counts only once its signature is right. The rule:
  - signed, right signature, timestamp newer than the last one of its stream (link id, system,
    component), and a new stream not more than a minute behind our clock: accepted;
  - unsigned or wrongly signed: accepted only for harmless types (a ground station's HEARTBEAT, a
    radio's RADIO_STATUS), otherwise rejected and counted.
"""

from __future__ import annotations

import hashlib
import time
from pathlib import Path
from typing import Callable

from taxitest.errors import InputError

KEY_BYTES = 32
HARMLESS_MESSAGE_IDS = frozenset({0, 109})  # HEARTBEAT, RADIO_STATUS
SIGNATURE_BYTES = 13  # link id (1), timestamp (6), signature (6)
MAVLINK2_MAGIC = 0xFD
SIGNED_FLAG = 0x01
EPOCH_2015 = 1420070400  # MAVLink signing timestamps count 10 µs units from 2015-01-01 [s since 1970]
NEW_STREAM_WINDOW = 60 * 100_000  # a new stream may start up to one minute behind our clock [10 µs]


def read_key(path: Path) -> bytes:
    """A 32-byte secret from a file holding 32 raw bytes or 64 hex digits."""
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise InputError(f"--signing-key {path}: cannot read the file ({exc.strerror})") from None
    if len(data) == KEY_BYTES:
        return data
    text = data.strip()
    if len(text) == 2 * KEY_BYTES:
        try:
            return bytes.fromhex(text.decode("ascii"))
        except (UnicodeDecodeError, ValueError):
            pass
    raise InputError(f"--signing-key {path}: expected {KEY_BYTES} raw bytes or {2 * KEY_BYTES} hex digits, "
                     f"found {len(data)} bytes")


def signing_time(wall: float) -> int:
    """A MAVLink signing timestamp [10 µs since 2015] for a wall-clock time [s since 1970]."""
    return int(max(wall - EPOCH_2015, 0.0) * 100_000)


class SigningGuard:
    """Signs outgoing packets of a packer and accepts or rejects (and counts) incoming ones."""

    def __init__(self, key: bytes, link_id: int = 0, wall: Callable[[], float] = time.time):
        if len(key) != KEY_BYTES:
            raise ValueError(f"signing key must be {KEY_BYTES} bytes")
        self.key = key
        self.link_id = link_id
        self.wall = wall
        self.rejected = 0
        self._streams: dict[tuple[int, int, int], int] = {}  # last accepted timestamp per stream

    def sign_with(self, mav) -> None:
        """Make the pymavlink packer `mav` sign what it packs (it then checks nothing: see accepts)."""
        mav.signing.secret_key = self.key
        mav.signing.sign_outgoing = True
        mav.signing.link_id = self.link_id
        mav.signing.timestamp = max(mav.signing.timestamp, signing_time(self.wall()))

    def accepts(self, msg) -> bool:
        """True when the decoded msg (parsed without a key) may be acted on; False counts a rejection."""
        if self._signature_ok(msg) or msg.get_msgId() in HARMLESS_MESSAGE_IDS:
            return True
        self.rejected += 1
        return False

    def _signature_ok(self, msg) -> bool:
        buf = bytes(msg.get_msgbuf())
        if len(buf) < 10 + 2 + SIGNATURE_BYTES or buf[0] != MAVLINK2_MAGIC or not buf[2] & SIGNED_FLAG:
            return False
        if hashlib.sha256(self.key + buf[:-6]).digest()[:6] != buf[-6:]:
            return False
        stream = (buf[-13], msg.get_srcSystem(), msg.get_srcComponent())
        stamp = int.from_bytes(buf[-12:-6], "little")
        last = self._streams.get(stream)
        if last is not None and stamp <= last:
            return False  # a replay, or out of order
        if last is None and stamp + NEW_STREAM_WINDOW < signing_time(self.wall()):
            return False  # a new stream from more than a minute ago: a recording played back
        self._streams[stream] = stamp
        return True
