"""Leader–follower formation flight from the ground station.

`geometry` (flat-earth offsets), `path` (the virtual leader's route: timed waypoints
or shapes), `clock` (the vehicles' simulated time), `leader` (the broadcasting
virtual leader), `spec` (input and its checks), `formation` (check, configure,
engage, feed) and `command` (``gcs formation``). Nothing is imported here, so the
app can use `geometry` without loading the path interpolation.
"""

__all__ = []
