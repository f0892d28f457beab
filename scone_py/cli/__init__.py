"""The ``scone-py`` command line (``scone-py --help``; the commands: README.md and docs/).

Every command goes through ``scone_py.api`` (and, for sweeps, the studies layer above it). Mistakes in the input
are reported with file, line and column and exit code 2, never a traceback.
"""
from scone_py.cli.main import EXIT_INTERNAL, EXIT_USER_ERROR, console_main, main

__all__ = ["EXIT_INTERNAL", "EXIT_USER_ERROR", "console_main", "main"]
