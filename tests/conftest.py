"""Shared fixtures: a seeded rng, the real data folder (skip when absent), a CLI runner."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, settings

# Hypothesis profiles. "ci" (the default): a bounded, derandomized run, so that CI is fast and
# repeatable; "long" for local runs: ``pytest --hypothesis-profile=long`` (see README, "Errors").
settings.register_profile("ci", max_examples=60, deadline=None, derandomize=True, print_blob=True,
                          suppress_health_check=[HealthCheck.too_slow])
settings.register_profile("long", max_examples=2000, deadline=None, print_blob=True,
                          suppress_health_check=[HealthCheck.too_slow])
settings.load_profile("ci")

ROOT = Path(__file__).resolve().parent.parent
DATA = ROOT.parent / "shared" / "data"


@pytest.fixture
def rng():
    """A seeded generator: every random test is reproducible."""
    return np.random.default_rng(12345)


def data_path(*parts: str) -> Path:
    """Path into ../shared/data; skips the test with a reason when it is absent."""
    p = DATA.joinpath(*parts)
    if not p.exists():
        pytest.skip(f"real data not available: {p} (see ../shared/data/README.md)")
    return p


@pytest.fixture
def shared_data():
    """Function ``shared_data('merton1', '2D', '001.P')`` returning the path or skipping."""
    return data_path


@pytest.fixture
def runner():
    from click.testing import CliRunner

    try:
        return CliRunner(mix_stderr=False)
    except TypeError:  # click >= 8.2 keeps stderr apart by default
        return CliRunner()


@pytest.fixture
def cli():
    from ptzcal.cli.main import cli as group

    return group
