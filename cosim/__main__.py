"""``python -m cosim``: the same as the ``ansftsmc`` command."""
import sys

from cosim.cli import main

sys.exit(main())
