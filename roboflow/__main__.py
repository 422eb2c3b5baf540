"""``python -m roboflow``: the same as the ``roboflow`` command."""

import sys

from roboflow.cli import main

sys.exit(main())
