"""``python -m ptzcal``."""

from .cli.main import main

main()
