"""Vehicle physics: rigid body, airframes, wind, sensors and terrain.

``sim`` knows nothing of MAVLink or control. Everything is in SI units and
radians; frames are NED (north-east-down) and body (forward-right-down).
"""

__all__: list[str] = []
