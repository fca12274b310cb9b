"""How a mission's items are numbered on the wire: the MAVLink standard's or ArduPilot's.

Inside the autopilot a mission is its items, numbered 0..n-1 (``MissionItem.seq``), and
nothing else. On the wire two conventions exist:

* ``STANDARD`` (mavlink.io mission protocol): seq 0 is the first mission item;
* ``ARDUPILOT``: seq 0 is **home** and the mission is seq 1..n. The vehicle writes its
  home into item 0 when a mission is downloaded; an uploaded item 0 is taken as home's
  slot and never flown (ArduPilot overwrites it with its own home); MISSION_CURRENT,
  MISSION_ITEM_REACHED, MISSION_SET_CURRENT, MAV_CMD_DO_SET_MISSION_CURRENT,
  MAV_CMD_MISSION_START and DO_JUMP targets all count that way; MISSION_CURRENT's
  ``total`` leaves home out (the spec: "if the autopilot stores its home location as part
  of the mission this will be excluded from the total"). Asking for seq 0 as the current
  item restarts the mission at its first item.

Which one holds follows from who the vehicle says it is (``identity.MISSION_NUMBERING``):
every ground station that talks to an ArduPilot vehicle (QGroundControl, Mission Planner,
MAVProxy, MAVSDK's mission_raw) puts home in item 0.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True, slots=True)
class MissionNumbering:
    name: str
    #: whether seq 0 on the wire is home
    home_item: bool

    @property
    def offset(self) -> int:
        """The wire seq of the mission's first item."""
        return 1 if self.home_item else 0

    def wire(self, index: int) -> int:
        """The wire seq of the mission's item ``index``."""
        return index + self.offset

    def count(self, n_items: int) -> int:
        """MISSION_COUNT of a mission of ``n_items`` (home included)."""
        return n_items + self.offset

    def index(self, seq: int, n_items: int) -> int | None:
        """The item a wire ``seq`` makes current (set current, mission start): home's seq 0
        names the first item; None when it names none."""
        i = max(0, seq - self.offset)
        return i if 0 <= seq and i < n_items else None


STANDARD = MissionNumbering("standard", home_item=False)
ARDUPILOT = MissionNumbering("ardupilot", home_item=True)

__all__ = ["ARDUPILOT", "STANDARD", "MissionNumbering"]
