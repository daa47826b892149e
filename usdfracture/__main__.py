"""``python -m usdfracture`` is the ``usdfracture`` command."""
from .cli import entry

entry()
