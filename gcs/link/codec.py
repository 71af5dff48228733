"""MAVLink 2 encoding and robust framing on top of pymavlink's generated dialect.

pymavlink's own parser skips a whole claimed frame when its CRC fails, so one garbage
byte that looks like a start marker can swallow the good packets behind it. `Framer`
instead advances one byte after any frame that does not check out, and resets at
datagram boundaries, so garbage costs only itself.
"""

from pymavlink.dialects.v20 import ardupilotmega as mavlink

__all__ = ["mavlink", "Framer", "Encoder", "FramerCounters"]

_V1, _V2 = 0xFE, 0xFD
_SIGNED = 0x01
_MAX_FRAME = 280


class FramerCounters:
    """Counts of what the framer threw away.

    Attributes
    ----------
    bad_bytes : int
        Bytes skipped because no valid frame started there.
    bad_frames : int
        Frames with a valid start and length but a wrong CRC or payload.
    unknown_frames : int
        Frames whose message id is not in the dialect (cannot be CRC-checked).
    rejected_frames : int
        Valid frames refused by signing (unsigned, wrong signature, replayed).
    """

    __slots__ = ("bad_bytes", "bad_frames", "unknown_frames", "rejected_frames")

    def __init__(self):
        self.bad_bytes = 0
        self.bad_frames = 0
        self.unknown_frames = 0
        self.rejected_frames = 0


class Framer:
    """Split a byte stream into checked MAVLink messages.

    Parameters
    ----------
    counters : FramerCounters, optional
        Shared counters to update; a fresh one by default.
    signing : gcs.link.signing.Signing, optional
        When set, each checked frame must also pass ``signing.check`` (signature and
        replay); a refused frame is skipped whole and counted in ``rejected_frames``.
    """

    def __init__(self, counters=None, signing=None):
        self._buf = bytearray()
        self._decoder = mavlink.MAVLink(None)
        self.counters = counters if counters is not None else FramerCounters()
        self.signing = signing

    def feed(self, data, *, datagram=False):
        """Add bytes and return the complete messages they finish.

        Parameters
        ----------
        data : bytes
            Received bytes.
        datagram : bool
            True when `data` is one whole datagram: a partial frame left at its end
            is garbage, not the start of the next datagram.

        Returns
        -------
        list of pymavlink message objects
        """
        buf = self._buf
        buf.extend(data)
        out = []
        pos = 0
        n = len(buf)
        while pos < n:
            b = buf[pos]
            if b != _V1 and b != _V2:
                nxt = _next_marker(buf, pos + 1)
                self.counters.bad_bytes += nxt - pos
                pos = nxt
                continue
            if b == _V2:
                if n - pos < 3:
                    if datagram:
                        self.counters.bad_bytes += n - pos
                        pos = n
                    break
                size = 12 + buf[pos + 1] + (13 if buf[pos + 2] & _SIGNED else 0)
            else:
                if n - pos < 2:
                    if datagram:
                        self.counters.bad_bytes += n - pos
                        pos = n
                    break
                size = 8 + buf[pos + 1]
            if n - pos < size:
                if datagram:
                    # a datagram does not continue: this start byte was noise
                    self.counters.bad_bytes += 1
                    pos += 1
                    continue
                break
            frame = buf[pos:pos + size]
            try:
                msg = self._decoder.decode(frame)
            except Exception:  # pymavlink raises MAVError and struct/index errors alike
                msg = None
                self.counters.bad_frames += 1
            if msg is None or msg.get_type().startswith("UNKNOWN"):
                if msg is not None:
                    self.counters.unknown_frames += 1
                # resynchronise on the next byte: the marker may have been noise
                self.counters.bad_bytes += 1
                pos += 1
                continue
            pos += size
            if self.signing is not None and self.signing.check(msg) is not None:
                # a whole, valid frame that is not authentic: skip it, do not resync inside it
                self.counters.rejected_frames += 1
                continue
            out.append(msg)
        del buf[:pos]
        if datagram and buf:
            self.counters.bad_bytes += len(buf)
            buf.clear()
        elif len(buf) > 4 * _MAX_FRAME:
            # cannot happen with a valid stream; bound memory on hostile input
            self.counters.bad_bytes += len(buf)
            buf.clear()
        return out


class Encoder:
    """Pack messages as MAVLink 2 with one sender identity and sequence counter.

    Parameters
    ----------
    system_id, component_id : int
        The identity written into every packet.
    """

    def __init__(self, system_id, component_id):
        self._mav = mavlink.MAVLink(None, srcSystem=system_id, srcComponent=component_id)
        self.signing = None

    def attach_signing(self, signing, link_id):
        """Sign every packet from now on (as MAVLink link `link_id`) while `signing` has a key."""
        self.signing = signing
        signing.attach(self._mav, link_id)

    @property
    def system_id(self):
        """The sender system id."""
        return self._mav.srcSystem

    @property
    def component_id(self):
        """The sender component id."""
        return self._mav.srcComponent

    def pack(self, msg):
        """Return the wire bytes for `msg` (signed if signing is on); advance the sequence."""
        if self.signing is not None:
            self.signing.stamp(self._mav)
        buf = msg.pack(self._mav)
        self._mav.seq = (self._mav.seq + 1) % 256
        return bytes(buf)


def _next_marker(buf, start):
    i1 = buf.find(b"\xfd", start)
    i2 = buf.find(b"\xfe", start)
    cands = [i for i in (i1, i2) if i >= 0]
    return min(cands) if cands else len(buf)
