"""``python -m gearsym``."""

import sys

from .cli import main

sys.exit(main())
