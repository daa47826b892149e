"""``python -m usdfracture`` is the ``usdfracture`` command."""
import sys

from .cli import main

sys.exit(main())
