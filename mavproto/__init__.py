"""MAVLink 2 protocol pieces that the vehicle and the ground station share.

Neither `autopilot` nor `gcs` may import the other, yet both ends must apply the same
protocol rules; what is the same on both sides lives here, over pymavlink alone.
"""

__all__: list[str] = []
