"""The regression cases: every ptzcal command on small seeded synthetic inputs.

Order matters when regenerating: a case may read what an earlier case wrote into ``inputs/``
(``synth rig`` makes the points that ``estimate`` reads, and so on). In the test each case runs on a
copy of the committed ``inputs/``, so cases are independent there.

To add a command: append a Case, add a tolerance block to ``tolerances.yaml`` if the defaults do not fit
(with the reason), and run ``python -m tests.regression.regenerate --only NAME``.
"""

from __future__ import annotations

from .harness import Case

CASES: list[Case] = [
]


def by_name() -> dict[str, Case]:
    return {c.name: c for c in CASES}
