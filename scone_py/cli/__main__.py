"""``python -m scone_py.cli``: the same as the ``scone-py`` command."""
import sys

from scone_py.cli.main import main

sys.exit(main())
