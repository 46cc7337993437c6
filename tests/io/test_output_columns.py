"""ptzcal.io.output.dumps_columns: the same text as dumps() of the row mappings, for every format."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from ptzcal.io.output import dumps, dumps_columns, to_builtin


def _rows(columns, extra):
    n = len(next(iter(columns.values())))
    return [{k: to_builtin(np.asarray(c)[i] + 0.0 if np.asarray(c).dtype.kind == "f" else np.asarray(c)[i])
             for k, c in columns.items()} | to_builtin(extra) for i in range(n)]


@pytest.mark.parametrize("fmt", ["yaml", "json", "csv"])
@pytest.mark.parametrize("single", [False, True])
def test_columns_serialize_like_rows(rng, fmt, single):
    u = rng.uniform(-1e3, 1e3, 50)
    u[[3, 7]] = np.nan, -0.0
    columns = {"u": u, "n": np.arange(50), "in_view": u > 0, "w": np.full(50, np.inf)}
    extra = {"zoom": np.float64(0.25), "units": "deg"}
    rows = _rows(columns, extra)
    assert dumps_columns(columns, fmt, extra, single) == dumps(rows[0] if single else rows, fmt)


def test_non_finite_become_null_and_minus_zero_zero():
    text = dumps_columns({"tilt_deg": np.array([-0.0, np.nan, 1.5])}, "yaml")
    assert yaml.safe_load(text) == [{"tilt_deg": 0.0}, {"tilt_deg": None}, {"tilt_deg": 1.5}]
    assert "-0.0" not in text
