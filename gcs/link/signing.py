"""MAVLink 2 message signing in the ground station: the shared policy of `mavproto.signing`.

The same rules as the vehicle's (key files 0600, replay protection per stream, only
RADIO_STATUS and RADIO accepted unsigned); what differs is the error: a key problem
here is a `GcsError`, so the CLI and the app report it as bad input in one line.
"""

from __future__ import annotations

import contextlib
import os
from pathlib import Path

from mavproto import signing as _shared
from mavproto.signing import (KEY_LENGTH, UNSIGNED_ALLOWED, SigningCounters, generate_key,
                              is_signed_frame, signing_timestamp)
from gcs.errors import GcsError

__all__ = [
    "KEY_LENGTH", "UNSIGNED_ALLOWED", "SigningKeyError", "SigningCounters", "Signing",
    "generate_key", "read_key_file", "write_key_file", "signing_timestamp", "is_signed_frame",
]


class SigningKeyError(GcsError, _shared.SigningKeyError):
    """A signing key or key file is unusable; the message says which and why."""


@contextlib.contextmanager
def _as_gcs_error():
    try:
        yield
    except SigningKeyError:
        raise
    except _shared.SigningKeyError as exc:
        raise SigningKeyError(str(exc)) from None


class Signing(_shared.Signing):
    __doc__ = _shared.Signing.__doc__

    def set_key(self, key: bytes | None) -> None:
        with _as_gcs_error():
            super().set_key(key)


def read_key_file(path: str | os.PathLike) -> bytes:
    """The key in ``path`` (see `mavproto.signing.read_key_file`); raises `SigningKeyError`."""
    with _as_gcs_error():
        return _shared.read_key_file(path)


def write_key_file(path: str | os.PathLike, key: bytes) -> Path:
    """Write ``key`` to ``path`` as 0600 hex (see `mavproto.signing.write_key_file`)."""
    with _as_gcs_error():
        return _shared.write_key_file(path, key)
