"""MAVLink 2 signing for the HIL link: key files and a strict acceptance rule.

pymavlink asks allow_unsigned_callback about unsigned packets AND about packets whose signature
is wrong, so the callback here accepts only harmless, non-command types (a ground station's
HEARTBEAT, a radio's RADIO_STATUS) and counts every other rejection.
"""

from __future__ import annotations

from pathlib import Path

from taxitest.errors import InputError

KEY_BYTES = 32
HARMLESS_MESSAGE_IDS = frozenset({0, 109})  # HEARTBEAT, RADIO_STATUS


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


class SigningGuard:
    """Turns signing on for a connection and counts the packets it rejects."""

    def __init__(self, key: bytes, link_id: int = 0):
        if len(key) != KEY_BYTES:
            raise ValueError(f"signing key must be {KEY_BYTES} bytes")
        self.key = key
        self.link_id = link_id
        self.rejected = 0

    def attach(self, conn) -> None:
        conn.setup_signing(self.key, sign_outgoing=True, allow_unsigned_callback=self._allow, link_id=self.link_id)

    def _allow(self, mav, message_id: int) -> bool:
        if message_id in HARMLESS_MESSAGE_IDS:
            return True
        self.rejected += 1
        return False
