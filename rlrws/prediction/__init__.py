"""Traffic prediction: Payne-Whitham model, UKF state estimation, 10 s look-ahead.

The package imports none of its modules: `rlrws.prediction.settings` must load without the
filter stack of `predictor` (filterpy, scipy.stats), so import from the modules
themselves (`rlrws.prediction.predictor.TrafficPredictor`).
"""
