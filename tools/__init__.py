"""Command-line tools of the project: ``usv reproduce``, ``usv bench``, ... (``tools.cli``)."""
