"""``python -m bottomfollow``: the same as the ``bottomfollow`` console script."""

import sys

from bottomfollow.designer.cli import main

sys.exit(main())
