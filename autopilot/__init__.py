"""The autopilot: control laws, guidance, allocation, and the process that runs them."""

import core  # noqa: E402,F401 - the compiled cores' guard, before any of them loads (core/native.py)
