"""Command-line tools of the project: ``usv reproduce``, ``usv bench``, ... (``tools.cli``)."""

import core  # noqa: E402,F401 - the compiled cores' guard, before any of them loads (core/native.py)
