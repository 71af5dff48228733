"""Screens of the ground-station app: one per mode, plus modals."""

__all__ = []
