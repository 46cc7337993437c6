"""The command-line interface: thin modules, one per command, shared options in :mod:`.options`."""
