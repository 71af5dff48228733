"""Terrain-frame mission items for the plane's AUTO (MAV_FRAME_GLOBAL_TERRAIN_ALT, 10 and 11).

With the on-board terrain database (:mod:`autopilot.flight.terrain_data`, handed to the
flight controller as ``fc.terrain`` by the runner) and ``TERRAIN_ENABLE`` 1, an item's
altitude is metres above the terrain at its position, as in ArduPilot: the target
height is the terrain there plus the item's altitude. A terrain-frame waypoint is flown
by :class:`TerrainTrack`, whose height demand comes from the
:class:`~autopilot.flight.control.terrain_follow.TerrainFollower` over this leg and the
terrain-frame legs after it. Without data (no database, disabled, or off the grid) the
item flies relative to home, with a notice.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from autopilot.flight.control.terrain_follow import TerrainFollower
from autopilot.flight.mission import commands as cmd
from autopilot.flight.modes.plane.behaviours import Track

if TYPE_CHECKING:  # pragma: no cover - typing only
    from autopilot.flight.controller import FlightController
    from autopilot.interface import MissionItem

__all__ = ["terrain_height_function", "terrain_target", "TerrainTrack", "FOLLOW_CLIMB_FRACTION"]

# The climb envelope assumes this fraction of TECS_CLMB_MAX: TECS reaches its climb
# limit only at full throttle, and the height reference needs a few seconds to get there.
FOLLOW_CLIMB_FRACTION = 0.6


def terrain_height_function(fc: "FlightController"):
    """Terrain heights up in the estimator frame as a function of (north, east), or None without data."""
    data = getattr(fc, "terrain", None)
    origin = fc.nav.origin
    if data is None or origin is None or not int(fc.params.get("TERRAIN_ENABLE")):
        return None
    dn, de = data.offset_of(origin)
    base = origin.alt_amsl
    return lambda north, east: data.height_grid(dn + north, de + east) - base


def terrain_target(fc: "FlightController", item: "MissionItem", seq: int | None = None):
    """The item's position with its altitude above terrain applied, or None if it is not a terrain item.

    Returns ``None`` for other frames, and (with a notice) when there is no terrain data
    at the item: the caller then flies the altitude relative to home.
    """
    if item.frame not in cmd.TERRAIN_FRAMES:
        return None
    heights = terrain_height_function(fc)
    where = f"#{seq}" if seq is not None else "item"
    if heights is None:
        fc.log(5, f"Terrain: no terrain data; {where} altitude taken above home")
        return None
    north, east, _ = fc.item_position(item)
    h = float(heights(north, east))
    if not math.isfinite(h):
        fc.log(4, f"Terrain: {where} is off the terrain database; altitude taken above home")
        return None
    return (north, east, -(h + item.alt))


def _following(fc: "FlightController", seq: int, agl: float, lookahead: float):
    """Corners after waypoint ``seq`` (its height above terrain ``agl``) and each leg's floor height.

    The terrain-frame waypoints that follow, up to ``lookahead`` along them; a leg's floor
    is the lower of its ends' heights above terrain. A terrain-frame loiter ends the
    list: its centre is a corner whose floor is the loiter's own height, so the plane
    arrives high enough to circle there.
    """
    corners, floors = [], []
    items = fc.executor.items
    heights = terrain_height_function(fc)
    travelled = 0.0
    last = None
    for k in range(seq + 1, len(items)):
        item = items[k]
        if item.command not in cmd.NAV_COMMANDS:
            if item.command in (cmd.DO_JUMP, cmd.DO_LAND_START):
                break
            continue  # DO_CHANGE_SPEED and the like: the path goes on
        loiter = item.command in (cmd.NAV_LOITER_UNLIM, cmd.NAV_LOITER_TIME, cmd.NAV_LOITER_TURNS)
        if heights is None or item.frame not in cmd.TERRAIN_FRAMES or not (
                loiter or item.command == cmd.NAV_WAYPOINT):
            break
        north, east, _ = fc.item_position(item)
        h = float(heights(north, east))
        if not math.isfinite(h):
            break
        if last is not None:
            travelled += math.hypot(north - last[0], east - last[1])
        corners.append((north, east, h + item.alt))
        floors.append(item.alt if loiter else min(agl, item.alt))
        agl, last = item.alt, (north, east)
        if loiter or travelled > lookahead:
            break
    return corners, floors


class TerrainTrack(Track):
    """A track to a terrain-frame waypoint whose height demand follows the terrain.

    Parameters
    ----------
    fc : FlightController
    destination : (north, east, down)
        The waypoint with its terrain height applied (:func:`terrain_target`).
    origin : (north, east, down) or None
    radius : float or None
    agl : float
        The waypoint's height above terrain (m).
    seq : int
        Its mission index (the legs after it extend the look-ahead).
    """

    def __init__(self, fc: "FlightController", destination, origin=None, radius: float | None = None,
                 agl: float = 0.0, seq: int = 0):
        super().__init__(fc, destination, origin=origin, radius=radius)
        self.agl = float(agl)
        self.seq = seq
        self.follower: TerrainFollower | None = None

    def start(self) -> None:
        super().start()
        fc = self.fc
        heights = terrain_height_function(fc)
        if heights is None:
            return
        o, d = self.origin, self.destination
        ground = float(heights(o[0], o[1]))
        origin_agl = -o[2] - ground if math.isfinite(ground) else self.agl
        lookahead = fc.params.get("TERRAIN_LOOKAHD")
        corners, floors = _following(fc, self.seq, self.agl, lookahead)
        pilot = fc.pilot
        speed = max(fc.nav.groundspeed, pilot.cruise_speed)
        self.follower = TerrainFollower(
            [(o[0], o[1], -o[2]), (d[0], d[1], -d[2])] + corners,
            [max(0.0, min(origin_agl, self.agl))] + floors,
            heights, climb_rate=FOLLOW_CLIMB_FRACTION * pilot.tecs.params.clmb_max, speed=speed,
            lookahead=lookahead, spacing=0.5 * fc.params.get("TERRAIN_SPACING"))

    def _height_demand(self) -> float:
        if self.follower is None:
            return super()._height_demand()
        nav = self.fc.nav
        p = nav.position_ned
        lead = nav.groundspeed * self.fc.pilot.tecs.params.hdem_tconst
        return self.follower.demand(p[0], p[1], lead)
