"""Widgets of the ground-station app: one data item each."""

__all__ = []
