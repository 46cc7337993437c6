"""ptzcal.io.output.dumps_columns: the same text as dumps() of the row mappings, for every format."""

from __future__ import annotations

import numpy as np
import pytest
import yaml
from hypothesis import given
from hypothesis import strategies as st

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


# ----- issue 12: YAML of large tables written row by row (PyYAML's node graph cost 914 MB for 2x10^5 rows)

_scalar = st.one_of(st.none(), st.booleans(), st.integers(-10**6, 10**6), st.floats(width=64), st.text(max_size=80))
_column = st.one_of(st.lists(st.floats(width=64)).map(lambda v: np.array(v, dtype=np.float64)),
                    st.lists(st.integers(-2**62, 2**62)).map(lambda v: np.array(v, dtype=np.int64)),
                    st.lists(st.booleans()).map(lambda v: np.array(v, dtype=bool)))


@given(columns=st.dictionaries(st.sampled_from(["u", "v", "pan_deg", "in_view", "null", "k2", "On"]), _column,
                               min_size=1, max_size=4),
       extra=st.dictionaries(st.sampled_from(["zoom", "source", "yes", "tilt-deg", "note"]),
                             st.one_of(_scalar, st.lists(st.floats(-5, 5), max_size=3)), max_size=3))
def test_yaml_rows_are_the_text_pyyaml_writes(columns, extra):
    n = min(len(c) for c in columns.values())
    columns = {k: c[:n] for k, c in columns.items()}
    assert dumps_columns(columns, "yaml", extra) == dumps(_rows(columns, extra), plain=True)


def test_yaml_rows_of_a_large_table_are_fast():
    """2x10^5 rows of 6 columns: well under the 27 s PyYAML took (a guard, not a benchmark: 10 s)."""
    import time

    rng = np.random.default_rng(0)
    columns = {k: rng.normal(size=200_000) for k in ("u", "v", "pan_deg", "tilt_deg", "delta_pan_deg", "t_s")}
    t0 = time.perf_counter()
    text = dumps_columns(columns, "yaml", {"zoom": 1.0})
    assert time.perf_counter() - t0 < 10.0
    assert text.count("\n- u: ") == 199_999 and yaml.safe_load(text[:2000].rsplit("\n- ", 1)[0])[0]["zoom"] == 1.0
