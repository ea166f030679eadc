"""``python -m rudder_fd`` runs the ``rudder-fd`` command."""
from __future__ import annotations

import sys

from rudder_fd.cli import main

if __name__ == '__main__':
    sys.exit(main())
