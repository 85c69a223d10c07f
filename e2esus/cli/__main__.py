"""``python -m e2esus.cli``: the ``e2esus`` command."""

import sys

from . import main

if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
