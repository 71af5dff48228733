"""The flight controller as if on board: estimator, control, modes, missions and MAVLink."""

__all__: list[str] = []
