"""``python -m exercises``: release, check, grade, bundle (see exercises/README.md)."""

import sys

from exercises.cli import main

sys.exit(main())
