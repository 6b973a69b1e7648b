"""``python -m dolfinx_cell``: see :mod:`dolfinx_cell.cli`."""

import sys

from .cli import main

if __name__ == "__main__":
    sys.exit(main())
