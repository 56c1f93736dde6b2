"""Traffic prediction: Payne-Whitham model, UKF state estimation, 10 s look-ahead."""

from rlrws.prediction.predictor import PredictorSettings, TrafficPredictor
from rlrws.prediction.pw_model import critical_density, equilibrium_speed, pw_step
from rlrws.prediction.timing import PredictionTimings, time_prediction

__all__ = [
    "PredictionTimings",
    "PredictorSettings",
    "TrafficPredictor",
    "critical_density",
    "equilibrium_speed",
    "pw_step",
    "time_prediction",
]
