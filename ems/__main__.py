"""``python -m ems``: the command line (``ems.cli``)."""
import sys

from ems.cli import main

sys.exit(main())
