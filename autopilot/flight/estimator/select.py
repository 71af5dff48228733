"""Choosing the estimator: ``AHRS_EKF_TYPE`` (read at start, as ArduPilot's needs a reboot).

=====  ==========================================================
value  estimator
=====  ==========================================================
0      :class:`ComplementaryEstimator` (ArduPilot's DCM analogue)
2      :class:`ErrorStateEkf` (the default)
10     :class:`HInfinityFilter` (the thesis's H∞ filter)
=====  ==========================================================

ArduPilot's 10 is its SITL truth pass-through; skyloop's truth estimator is a
test option of the runner (``RunnerConfig(estimator="truth")``) instead, so 10
is free for the H∞ filter.
"""

from __future__ import annotations

from autopilot.flight.estimator.complementary import ComplementaryEstimator
from autopilot.flight.estimator.ekf import ErrorStateEkf
from autopilot.flight.estimator.hinf_filter import HInfinityFilter
from autopilot.params import ParamSpec, ParamStore, ParamType, param_group

__all__ = ["EKF_TYPE_PARAMS", "ESTIMATOR_TYPES", "make_estimator"]

ESTIMATOR_TYPES = {0: ComplementaryEstimator, 2: ErrorStateEkf, 10: HInfinityFilter}

EKF_TYPE_PARAMS = (
    param_group(
        "AHRS_",
        ParamSpec("EKF_TYPE", 2, "", type=ParamType.INT8, reboot_required=True,
                  values={0: "Complementary (DCM)", 2: "EKF", 10: "H-infinity"},
                  description="Navigation filter, chosen at start"),
    ),
)


def make_estimator(params: ParamStore, rate: float = 100.0, kind: int | None = None):
    """The estimator ``AHRS_EKF_TYPE`` (or ``kind``) selects, built on ``params``.

    Raises
    ------
    ValueError
        for a number that names no estimator.
    """
    number = int(params.get("AHRS_EKF_TYPE")) if kind is None else int(kind)
    cls = ESTIMATOR_TYPES.get(number)
    if cls is None:
        raise ValueError(f"AHRS_EKF_TYPE {number} names no estimator; choose one of "
                         f"{sorted(ESTIMATOR_TYPES)}")
    return cls(params, rate=rate)
