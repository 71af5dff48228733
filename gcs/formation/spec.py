"""What a formation is: leader, followers, offsets; parsed and checked before anything flies.

Offsets follow ArduPilot's FOLL_OFS_X/Y/Z: metres north/forward, east/right and down
(+Z flies below the leader), in the NED frame (FOLL_OFS_TYPE 0) or relative to the
leader's heading (1). Every check that can fail on the input alone is done here, so a
bad command line is refused in one line before any link is opened; the checks that
need the vehicles (ids heard, FOLL_DIST_MAX) only read from them (`check_dist_max`).
"""

import math
import re
from dataclasses import dataclass

from gcs.errors import GcsError

__all__ = ["FormationInputError", "FormationSpec", "parse_ids", "parse_offsets",
           "OFFSET_LIMIT", "FRAMES", "GCS_SYSTEM_IDS"]

OFFSET_LIMIT = 100.0  # m, ArduPilot's FOLL_OFS_* range
FRAMES = {"ned": 0, "relative": 1}  # → FOLL_OFS_TYPE
GCS_SYSTEM_IDS = frozenset({255})  # taken by ground stations


class FormationInputError(GcsError, ValueError):
    """The formation asked for cannot be flown (one line saying why)."""


def parse_ids(text, what="system ids"):
    """``"2,3"`` or ``"2-11,20"`` → a tuple of ints in the order given (duplicates kept,
    for `FormationSpec` to name).

    Raises
    ------
    FormationInputError
    """
    out = []
    for part in (p.strip() for p in str(text).split(",")):
        m = re.fullmatch(r"(\d+)(?:\s*-\s*(\d+))?", part)
        if m is None:
            raise FormationInputError(f"{what}: {part!r} is not a system id or a range like 2-5")
        lo = int(m.group(1))
        hi = int(m.group(2)) if m.group(2) else lo
        if hi < lo:
            raise FormationInputError(f"{what}: range {part!r} runs backwards")
        out.extend(range(lo, hi + 1))
    return tuple(out)


def parse_offsets(text):
    """``"x,y,z;x,y,z"`` (m) → a tuple of (x, y, z) tuples.

    Raises
    ------
    FormationInputError
    """
    out = []
    for i, part in enumerate(p.strip() for p in str(text).split(";")):
        if not part:
            continue
        fields = [f.strip() for f in part.split(",")]
        if len(fields) != 3:
            raise FormationInputError(f"offset {i + 1} {part!r}: expected x,y,z in metres")
        try:
            xyz = tuple(float(f) for f in fields)
        except ValueError:
            raise FormationInputError(f"offset {i + 1} {part!r}: not three numbers") from None
        if not all(math.isfinite(v) for v in xyz):
            raise FormationInputError(f"offset {i + 1} {part!r}: numbers must be finite")
        out.append(xyz)
    if not out:
        raise FormationInputError("no offsets given: one x,y,z per follower, separated by ';'")
    return tuple(out)


@dataclass(frozen=True)
class FormationSpec:
    """A leader and its followers with their offsets.

    Attributes
    ----------
    leader : int or None
        A real leader's system id; None for the virtual leader.
    leader_sysid : int
        The system id followers follow (the real leader's, or the virtual one's).
    followers : tuple of int
    offsets : tuple of (x, y, z)
        One per follower, m (FOLL_OFS_X/Y/Z).
    frame : str
        ``ned`` or ``relative`` (FOLL_OFS_TYPE 0/1).
    dist_max : float or None
        FOLL_DIST_MAX to set, m; None keeps each vehicle's own.
    alt_type : int
        FOLL_ALT_TYPE: 0 absolute (AMSL: the vertical separation is physical), 1 the
        leader's height above home read as height above each follower's home (homes set
        at arming differ by their altitude estimates: a metre is common).
    yaw_behave : int or None
        FOLL_YAW_BEHAVE to set, if any.
    pos_p : float or None
        FOLL_POS_P to set, if any.

    Raises
    ------
    FormationInputError
        On duplicate followers, a leader among them, offsets not one per follower or
        outside ±100 m, ids outside 1..254, an unknown frame.
    """

    leader: int
    leader_sysid: int
    followers: tuple
    offsets: tuple
    frame: str = "ned"
    dist_max: float = None
    alt_type: int = 0
    yaw_behave: int = None
    pos_p: float = None

    def __post_init__(self):
        if not self.followers:
            raise FormationInputError("no followers given")
        seen, dups = set(), []
        for s in self.followers:
            if s in seen and s not in dups:
                dups.append(s)
            seen.add(s)
        if dups:
            raise FormationInputError(
                f"duplicate follower system id(s) {', '.join(map(str, dups))}: each vehicle "
                "can keep one offset only")
        for s in (self.leader_sysid, *self.followers):
            if not 1 <= s <= 254:
                raise FormationInputError(f"system id {s} outside 1..254 (255 is the ground station)")
        if self.leader_sysid in seen:
            who = "the leader" if self.leader is not None else "the virtual leader's id"
            raise FormationInputError(
                f"{who} ({self.leader_sysid}) is also listed as a follower")
        if len(self.offsets) != len(self.followers):
            raise FormationInputError(
                f"{len(self.followers)} followers but {len(self.offsets)} offsets: give one x,y,z each")
        for s, xyz in zip(self.followers, self.offsets):
            for axis, v in zip("XYZ", xyz):
                if abs(v) > OFFSET_LIMIT:
                    raise FormationInputError(
                        f"follower {s}: FOLL_OFS_{axis} {v:g} m outside ±{OFFSET_LIMIT:g} m")
        if self.frame not in FRAMES:
            raise FormationInputError(f"frame {self.frame!r}: use ned or relative")
        if self.dist_max is not None and not 1.0 <= self.dist_max <= 1000.0:
            raise FormationInputError(f"FOLL_DIST_MAX {self.dist_max:g} m outside 1..1000 m")
        if self.dist_max is not None:
            self.check_dist_max({s: self.dist_max for s in self.followers})
        if self.pos_p is not None and not 0.01 <= self.pos_p <= 1.0:
            raise FormationInputError(f"FOLL_POS_P {self.pos_p:g} outside 0.01..1")
        if self.yaw_behave is not None and self.yaw_behave not in (0, 1, 2, 3):
            raise FormationInputError(f"FOLL_YAW_BEHAVE {self.yaw_behave} is not 0..3")
        if self.alt_type not in (0, 1):
            raise FormationInputError(f"FOLL_ALT_TYPE {self.alt_type} is not 0 or 1")

    def offset_of(self, follower):
        """(x, y, z) of one follower, m."""
        return self.offsets[self.followers.index(follower)]

    def check_dist_max(self, dist_max):
        """Refuse any offset longer than its follower's FOLL_DIST_MAX.

        Parameters
        ----------
        dist_max : dict of int to float
            FOLL_DIST_MAX per follower system id, m (followers missing are not checked).

        Raises
        ------
        FormationInputError
        """
        for s, xyz in zip(self.followers, self.offsets):
            limit = dist_max.get(s)
            length = math.sqrt(sum(v * v for v in xyz))
            if limit is not None and limit > 0 and length > limit:
                raise FormationInputError(
                    f"follower {s}: offset {','.join(f'{v:g}' for v in xyz)} is {length:.1f} m "
                    f"from the leader, beyond FOLL_DIST_MAX {limit:g} m (the vehicle would "
                    "refuse FOLLOW)")

    def follow_params(self, follower):
        """The FOLL_* values to set on one follower (name → value)."""
        x, y, z = self.offset_of(follower)
        values = {"FOLL_ENABLE": 1, "FOLL_SYSID": self.leader_sysid,
                  "FOLL_OFS_TYPE": FRAMES[self.frame], "FOLL_OFS_X": x, "FOLL_OFS_Y": y,
                  "FOLL_OFS_Z": z, "FOLL_ALT_TYPE": self.alt_type}
        if self.dist_max is not None:
            values["FOLL_DIST_MAX"] = self.dist_max
        if self.yaw_behave is not None:
            values["FOLL_YAW_BEHAVE"] = self.yaw_behave
        if self.pos_p is not None:
            values["FOLL_POS_P"] = self.pos_p
        return values
