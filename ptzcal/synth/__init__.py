"""Synthetic data with known truth: rigs (``rig``), rendered rotation pairs (``pair``), PTZ sweeps (``sweep``),
stacks of camera matrices (``stack``)."""
