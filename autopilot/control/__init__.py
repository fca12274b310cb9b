"""Trajectory-tracking controllers behind one interface (``interface.Controller``)."""
