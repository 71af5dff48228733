"""State estimation: an :class:`Estimator` turns sensor frames into a :class:`NavState`.

:class:`ComplementaryEstimator` is the default; :class:`TruthEstimator` is a test
option only (it needs the runner to pass the true state).
"""

from autopilot.flight.estimator.base import Estimator, Health, NavState
from autopilot.flight.estimator.complementary import ESTIMATOR_PARAMS, ComplementaryEstimator
from autopilot.flight.estimator.truth import TruthEstimator

__all__ = ["Estimator", "Health", "NavState", "ComplementaryEstimator", "TruthEstimator",
           "ESTIMATOR_PARAMS"]
