"""``python -m microdomains``: see :mod:`microdomains.cli`."""

import sys

from .cli import main

sys.exit(main())
