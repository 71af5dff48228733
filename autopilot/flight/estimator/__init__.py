"""State estimation: an :class:`Estimator` turns sensor frames into a :class:`NavState`.

``AHRS_EKF_TYPE`` picks the filter at start (:func:`make_estimator`): 0 the
:class:`ComplementaryEstimator`, 2 the :class:`ErrorStateEkf` (default), 10 the
:class:`HInfinityFilter`. :class:`TruthEstimator` is a test option only (it
needs the runner to pass the true state).
"""

from autopilot.flight.estimator.base import EKF_FLAGS, Estimator, EstimatorReport, Health, NavState
from autopilot.flight.estimator.complementary import ESTIMATOR_PARAMS as COMPLEMENTARY_PARAMS
from autopilot.flight.estimator.complementary import ComplementaryEstimator
from autopilot.flight.estimator.ekf import EKF_PARAMS, ErrorStateEkf
from autopilot.flight.estimator.hinf_filter import HINF_PARAMS, HInfinityFilter
from autopilot.flight.estimator.select import EKF_TYPE_PARAMS, ESTIMATOR_TYPES, make_estimator
from autopilot.flight.estimator.truth import TruthEstimator

# Every estimator's parameters: all exist whichever filter runs, so switching
# AHRS_EKF_TYPE (and rebooting) never meets a missing parameter.
ESTIMATOR_PARAMS = tuple(COMPLEMENTARY_PARAMS) + EKF_TYPE_PARAMS + EKF_PARAMS + HINF_PARAMS

__all__ = ["Estimator", "Health", "NavState", "EstimatorReport", "EKF_FLAGS",
           "ComplementaryEstimator", "ErrorStateEkf", "HInfinityFilter", "TruthEstimator",
           "ESTIMATOR_PARAMS", "ESTIMATOR_TYPES", "make_estimator"]
