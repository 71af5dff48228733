"""MAVLink 2 message signing, one policy for vehicle and ground station: key files, signatures, verification.

What mavlink.io's signing guide asks for, and how it is met here:

* A 32-byte secret shared by vehicle and ground station; every signed frame carries a
  link id, a 48-bit timestamp (10 µs units since 2015-01-01 GMT) and the first 48 bits
  of SHA-256(secret + header + payload + CRC + link id + timestamp). The signature is
  computed and checked by pymavlink (``MAVLink_message.sign_packet`` when packing,
  ``MAVLink.check_signature`` when receiving); this module only decides policy.
* Replay protection: per stream (link id, system id, component id) the timestamp must
  increase; the first frame of an unknown stream is refused when its timestamp is more
  than one minute behind our own clock (the guide's rule). A stream's timestamp is
  recorded only *after* the signature checks out. (pymavlink records it before, so one
  forged frame with a huge timestamp would lock the genuine sender out; we call its
  check on a scratch table instead.)
* Unsigned frames accepted while signing is on: RADIO_STATUS (109) and RADIO (166)
  only, the guide's example of radios that inject their own status and cannot sign.
  HEARTBEAT is *not* accepted unsigned: a spoofed GCS heartbeat would otherwise hold
  off the GCS failsafe. SETUP_SIGNING is accepted unsigned only while no key is set
  (there is nothing to sign it with yet); once a key is set, changing or removing it
  needs a frame signed with the current key.
* The key file holds the secret as 64 hexadecimal digits, mode 0600, written
  atomically; a key file readable by group or others is refused, as ssh refuses keys.

Examples
--------
>>> signing = Signing(generate_key())                       # doctest: +SKIP
>>> signing.attach(encoder_mav, link_id=0)                  # doctest: +SKIP
>>> reason = signing.check(received_message)                # None: accept
"""

from __future__ import annotations

import os
import secrets
import stat
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from pymavlink.dialects.v20 import ardupilotmega as mavlink

__all__ = [
    "KEY_LENGTH", "UNSIGNED_ALLOWED", "SigningKeyError", "SigningCounters", "Signing",
    "generate_key", "read_key_file", "write_key_file", "signing_timestamp", "is_signed_frame",
]

KEY_LENGTH = 32
_EPOCH_2015 = 1420070400.0             # 2015-01-01T00:00:00Z, the signing epoch
_NEW_STREAM_WINDOW = 6000 * 1000       # 60 s in 10 µs units (mavlink.io, pymavlink)
_SIGNED_FLAG = mavlink.MAVLINK_IFLAG_SIGNED
_MAX_STREAMS = 4096                    # bounds the stream table (only verified senders enter)

UNSIGNED_ALLOWED = frozenset({mavlink.MAVLINK_MSG_ID_RADIO_STATUS, mavlink.MAVLINK_MSG_ID_RADIO})


class SigningKeyError(ValueError):
    """A signing key or key file is unusable; the message says which and why."""


@dataclass
class SigningCounters:
    """What verification decided, since start.

    Attributes
    ----------
    accepted : int
        Correctly signed frames with a fresh timestamp.
    unsigned_allowed : int
        Unsigned frames of an allowed type (RADIO_STATUS, RADIO).
    rejected_unsigned : int
    rejected_signature : int
        Signed, but not with our key (or altered).
    rejected_replay : int
        Correctly signed but with an old timestamp: a replay or a stale stream.
    """

    accepted: int = 0
    unsigned_allowed: int = 0
    rejected_unsigned: int = 0
    rejected_signature: int = 0
    rejected_replay: int = 0

    @property
    def rejected(self) -> int:
        return self.rejected_unsigned + self.rejected_signature + self.rejected_replay


def signing_timestamp(unix_time: float) -> int:
    """The signing timestamp (10 µs units since 2015-01-01 GMT) of a Unix time."""
    return max(0, int((unix_time - _EPOCH_2015) * 100_000))


def generate_key() -> bytes:
    """A fresh 32-byte secret from the operating system's CSPRNG."""
    return secrets.token_bytes(KEY_LENGTH)


def _check_key(key: bytes) -> bytes:
    key = bytes(key)
    if len(key) != KEY_LENGTH:
        raise SigningKeyError(f"signing key must be {KEY_LENGTH} bytes, got {len(key)}")
    if not any(key):
        raise SigningKeyError("an all-zero signing key means 'signing off' in MAVLink; not usable")
    return key


def write_key_file(path: str | os.PathLike, key: bytes) -> Path:
    """Write ``key`` as hex to ``path`` (mode 0600, temporary file + fsync + rename)."""
    key = _check_key(key)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=path.name + ".", suffix=".tmp", dir=path.parent)
    try:
        os.fchmod(fd, 0o600)  # mkstemp already makes 0600; say so rather than rely on it
        with os.fdopen(fd, "w") as handle:
            handle.write(key.hex() + "\n")
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path


def read_key_file(path: str | os.PathLike) -> bytes:
    """The key in ``path`` (64 hex digits, or 32 raw bytes).

    Raises
    ------
    SigningKeyError
        when the file is missing, readable by group or others, or holds no valid key.
    """
    path = Path(path)
    try:
        mode = path.stat().st_mode
        data = path.read_bytes()
    except OSError as exc:
        raise SigningKeyError(f"cannot read signing key {path}: {exc.strerror or exc}") from None
    if mode & (stat.S_IRWXG | stat.S_IRWXO):
        raise SigningKeyError(f"signing key {path} is accessible by others "
                              f"(mode {stat.S_IMODE(mode):04o}); run: chmod 600 {path}")
    text = data.strip()
    if len(data) == KEY_LENGTH and not _is_hex(text):
        return _check_key(data)
    try:
        key = bytes.fromhex(text.decode("ascii"))
    except (UnicodeDecodeError, ValueError):
        raise SigningKeyError(f"signing key {path}: expected {2 * KEY_LENGTH} hexadecimal "
                              f"digits") from None
    try:
        return _check_key(key)
    except SigningKeyError as exc:
        raise SigningKeyError(f"signing key {path}: {exc}") from None


def _is_hex(text: bytes) -> bool:
    return len(text) == 2 * KEY_LENGTH and all(c in b"0123456789abcdefABCDEF" for c in text)


def is_signed_frame(buf: bytes) -> bool:
    """Whether a raw frame is a MAVLink 2 frame with the signed flag and its 13-byte block."""
    return len(buf) >= 25 and buf[0] == 0xFD and bool(buf[2] & _SIGNED_FLAG)


class Signing:
    """Signing state shared by every link of one endpoint (vehicle) or hub (ground station).

    Parameters
    ----------
    key : bytes or None
        The secret; None leaves signing off (every frame accepted, none signed).
    unix_clock : callable() -> float
        Wall-clock time for timestamps (never a simulated clock: timestamps must
        keep increasing across restarts).
    allow_unsigned : collection of int
        Message ids accepted unsigned while signing is on.
    """

    def __init__(self, key: bytes | None = None, unix_clock: Callable[[], float] = time.time,
                 allow_unsigned=UNSIGNED_ALLOWED):
        self._clock = unix_clock
        self.allow_unsigned = frozenset(allow_unsigned)
        self.counters = SigningCounters()
        self._key: bytes | None = None
        self._streams: dict[tuple[int, int, int], int] = {}
        self._encoders: list[tuple[object, int]] = []
        # pymavlink object used only for its signature arithmetic (check_signature)
        self._verifier = mavlink.MAVLink(None)
        self.set_key(key)

    @property
    def enabled(self) -> bool:
        """True while a key is set."""
        return self._key is not None

    @property
    def key(self) -> bytes | None:
        return self._key

    def set_key(self, key: bytes | None) -> None:
        """Use ``key`` from now on (None: signing off); every attached encoder follows."""
        self._key = None if key is None else _check_key(key)
        self._streams.clear()  # timestamps seen under another key say nothing about this one
        self._verifier.signing.secret_key = self._key
        for mav, link_id in self._encoders:
            self._configure(mav, link_id)

    def attach(self, mav, link_id: int) -> None:
        """Sign what the pymavlink ``MAVLink`` encoder ``mav`` packs, as link ``link_id``."""
        self._encoders.append((mav, int(link_id) & 0xFF))
        self._configure(mav, int(link_id) & 0xFF)

    def _configure(self, mav, link_id: int) -> None:
        sig = mav.signing
        sig.secret_key = self._key
        sig.link_id = link_id
        sig.sign_outgoing = self._key is not None
        sig.timestamp = max(sig.timestamp, signing_timestamp(self._clock()))

    def stamp(self, mav) -> None:
        """Before packing: keep the encoder's timestamp at or after the wall clock."""
        if self._key is not None:
            now = signing_timestamp(self._clock())
            if mav.signing.timestamp < now:
                mav.signing.timestamp = now

    def check(self, msg) -> str | None:
        """Why ``msg`` (a decoded pymavlink message) must be dropped, or None to accept it."""
        if self._key is None:
            return None
        buf = msg.get_msgbuf()
        if not is_signed_frame(buf):
            if msg.get_msgId() in self.allow_unsigned:
                self.counters.unsigned_allowed += 1
                return None
            self.counters.rejected_unsigned += 1
            return "unsigned"
        link_id = buf[-13]
        timestamp = int.from_bytes(buf[-12:-6], "little")
        stream = (link_id, msg.get_srcSystem(), msg.get_srcComponent())
        last = self._streams.get(stream)
        now = signing_timestamp(self._clock())
        if last is not None and timestamp <= last:
            self.counters.rejected_replay += 1
            return "replayed"
        if last is None and timestamp + _NEW_STREAM_WINDOW < now:
            self.counters.rejected_replay += 1
            return "stale timestamp"
        # pymavlink's check on a scratch table: it records the stream before comparing
        # signatures, which must not happen for a forged frame (see the module docstring)
        verifier = self._verifier.signing
        verifier.stream_timestamps = {}
        verifier.timestamp = 0
        if not self._verifier.check_signature(bytearray(buf), msg.get_srcSystem(),
                                              msg.get_srcComponent()):
            self.counters.rejected_signature += 1
            return "bad signature"
        if last is None and len(self._streams) >= _MAX_STREAMS:
            self._streams.pop(next(iter(self._streams)))
        self._streams[stream] = timestamp
        self.counters.accepted += 1
        return None
