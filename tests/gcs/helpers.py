"""Protocol-step helpers: a fake clock, an in-memory sender, vehicle-made messages."""

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from gcs.services.channel import RttEstimator

__all__ = ["Wire", "from_vehicle", "RttEstimator"]

_ENCODER = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
_DECODER = mavlink.MAVLink(None)


def from_vehicle(msg, system_id=1):
    """`msg` as received from vehicle `system_id` (packed and parsed, header and all)."""
    _ENCODER.srcSystem = system_id
    return _DECODER.decode(bytearray(msg.pack(_ENCODER)))


class Wire:
    """Collects what an operation sends."""

    def __init__(self):
        self.sent = []

    def __call__(self, msg):
        self.sent.append(msg)

    def types(self):
        return [m.get_type() for m in self.sent]

    def take(self):
        out, self.sent = self.sent, []
        return out
