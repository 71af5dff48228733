"""MAVLink 2 message signing on the vehicle: the shared policy of `mavproto.signing`.

The vehicle uses it as it is: its key errors are plain `ValueError`s
(`mavproto.signing.SigningKeyError`) that the endpoint reports and survives.
"""

from mavproto.signing import (KEY_LENGTH, UNSIGNED_ALLOWED, Signing, SigningCounters, SigningKeyError,
                              generate_key, is_signed_frame, read_key_file, signing_timestamp,
                              write_key_file)

__all__ = [
    "KEY_LENGTH", "UNSIGNED_ALLOWED", "SigningKeyError", "SigningCounters", "Signing",
    "generate_key", "read_key_file", "write_key_file", "signing_timestamp", "is_signed_frame",
]
