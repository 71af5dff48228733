"""Collects parameter groups and enforces the rules ground stations rely on."""

from __future__ import annotations

from typing import Iterable

from autopilot.params.spec import NAME_MAX, UNITS, USER_LEVELS, ParamSpec

__all__ = ["build_registry", "RegistryError"]


class RegistryError(ValueError):
    """A parameter declaration breaks a rule (duplicate, too long, default out of range)."""


def build_registry(groups: Iterable[Iterable[ParamSpec]]) -> tuple[ParamSpec, ...]:
    """All specs in a stable order (sorted by name, as ArduPilot lists them).

    Raises
    ------
    RegistryError
        on a duplicate name, a name longer than 16 characters, an unknown unit or
        user level, or a default that its own spec refuses.
    """
    seen: dict[str, ParamSpec] = {}
    for group in groups:
        for spec in group:
            if spec.name in seen:
                raise RegistryError(f"parameter {spec.name} declared twice")
            if not spec.name or len(spec.name) > NAME_MAX:
                raise RegistryError(f"parameter name {spec.name!r} must be 1..{NAME_MAX} characters")
            if spec.units not in UNITS:
                raise RegistryError(f"{spec.name}: unknown unit {spec.units!r}")
            if spec.user not in USER_LEVELS:
                raise RegistryError(f"{spec.name}: unknown user level {spec.user!r}")
            problem = spec.check(spec.default)
            if problem:
                raise RegistryError(f"default refused: {problem}")
            seen[spec.name] = spec
    return tuple(seen[name] for name in sorted(seen))
