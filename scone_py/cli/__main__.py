"""``python -m scone_py.cli``: the same as the ``scone-py`` command."""
import sys

from scone_py.cli.main import console_main

sys.exit(console_main())
