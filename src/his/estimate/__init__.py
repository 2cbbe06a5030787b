"""State estimation from the rig's sensors (issue 15): a Kalman filter on the 7-DOF car.

- :mod:`~his.estimate.model`: the estimator's state space (7-DOF + road + sensor biases)
  and its tuning (:class:`EstimatorConfig`).
- :mod:`~his.estimate.kalman`: the streaming filter (steady-state gain, time-varying
  Joseph update for invalid channels and irregular stamps, NIS, divergence resets).
- :mod:`~his.estimate.offline`: the filter over recorded channels (CSV, bag) and the MEM
  on its estimates.
"""

from his.estimate.kalman import EstimateSample, FilterOptions, KalmanEstimator
from his.estimate.model import (
    INPUT_CHANNELS,
    MEASURED_CHANNELS,
    STATE_NAMES,
    EstimatorConfig,
    EstimatorModel,
)

__all__ = ['INPUT_CHANNELS', 'MEASURED_CHANNELS', 'STATE_NAMES', 'EstimateSample',
           'EstimatorConfig', 'EstimatorModel', 'FilterOptions', 'KalmanEstimator']
