"""Fuzz test of the public math API (issue 9, item 8): only drake_grasp errors escape, and
every returned array is finite (normals and frames unit). Deterministic (tests/conftest.py)
and small here; ``benchmarks/studies/fuzz_counts.py`` runs the same calls >= 10,000 times and
counts."""

from __future__ import annotations

import pytest
from fuzz_public_api import calls, outcome
from hypothesis import HealthCheck, given, settings


@pytest.mark.slow
@settings(
    max_examples=150,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
)
@given(call=calls())
def test_public_api_raises_only_typed_errors_and_returns_finite_values(call):
    name, thunk = call
    result = outcome(name, thunk)
    assert result in ("ok", "typed"), result
