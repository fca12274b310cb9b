"""Navigation: received MAVLink navigation messages into the controller's ``Measurement``."""

from .estimator import NavEstimator

__all__ = ["NavEstimator"]
