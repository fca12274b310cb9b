"""Software-in-the-loop simulation: vessel dynamics, environment, sensors, thrusters."""

import core  # noqa: E402,F401 - the compiled cores' guard, before any of them loads (core/native.py)
