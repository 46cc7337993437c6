"""``python -m ptzcal``: the signal handlers first (see :mod:`ptzcal.cli.signals`), then the CLI."""

from .cli.signals import main

main()
