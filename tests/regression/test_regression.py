"""Golden-output regression of every ptzcal command (cases in cases.py, tolerances in tolerances.yaml).

A failure prints the numbers that moved (key, golden, got, |diff|, tol). If the change is intended,
regenerate: ``python -m tests.regression.regenerate --only CASE`` and commit the reviewed diff.
"""

from __future__ import annotations

import pytest

from .cases import CASES
from .harness import DATA, GOLDEN, check_case, copy_inputs, diff_table, run_case


@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_golden(case, tmp_path):
    if case.needs_data and not DATA.is_dir():
        pytest.skip(f"real data not available: {DATA} (see ../shared/data/README.md)")
    assert (GOLDEN / f"{case.name}.yaml").exists(), (
        f"no golden for {case.name}: run `python -m tests.regression.regenerate --only {case.name}`")
    folder = copy_inputs(tmp_path, exclude=case.produces)
    outcome = run_case(case, folder)
    bad = check_case(case, outcome)
    if bad:
        pytest.fail(diff_table(case.name, bad), pytrace=False)
