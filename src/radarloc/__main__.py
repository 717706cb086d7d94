"""``python -m radarloc``."""

from .cli import entry

entry()
