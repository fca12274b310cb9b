"""Guidance: smooth time-parameterised references for the trajectory-tracking laws (docs/guidance.md)."""
