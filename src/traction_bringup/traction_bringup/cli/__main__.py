"""``python -m traction_bringup.cli``: the ``traction`` command."""

import sys

from traction_bringup.cli import main

sys.exit(main())
