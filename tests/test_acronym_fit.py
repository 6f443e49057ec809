"""The acronym fit's scores at the table's prevalence (benchmarks/studies/acronym_fit.py).

A balanced sample (half FleX successes, half failures) measures both classes' rates; the
fit's choice is made at the table's success rate by weighting each class to it. Numbers
derived by hand:

* 40 of 50 successes held and 42 of 50 failures dropped (rates 0.8 and 0.84) at a success
  rate of 0.78: accuracy 0.78 x 0.8 + 0.22 x 0.84 = 0.8088; we hold 0.78 x 0.8 + 0.22 x 0.16
  = 0.6592, chance agreement 0.78 x 0.6592 + 0.22 x 0.3408 = 0.589152, kappa (0.8088 -
  0.589152) / (1 - 0.589152) = 0.534621.
* At the sample's own rate (0.5) the weights are 1: the plain accuracy 0.82 and Cohen's kappa
  0.64 of the unweighted confusion.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks" / "studies"))
from acronym_fit import at_prevalence


def test_a_balanced_confusion_at_the_tables_rate_by_hand():
    accuracy, kappa = at_prevalence((40, 10, 8, 42), 0.78)
    assert accuracy == pytest.approx(0.8088)
    assert kappa == pytest.approx(0.534621, abs=1e-6)


def test_at_the_samples_own_rate_it_is_the_plain_score():
    from drake_grasp.field.agreement import agreement

    accuracy, kappa = at_prevalence((40, 10, 8, 42), 0.5)
    plain = agreement([1] * 50 + [0] * 50, [1] * 40 + [0] * 10 + [1] * 8 + [0] * 42)
    assert accuracy == pytest.approx(plain.accuracy) and accuracy == pytest.approx(0.82)
    assert kappa == pytest.approx(plain.kappa) and kappa == pytest.approx(0.64)


@given(
    st.integers(1, 60),
    st.integers(0, 60),
    st.integers(0, 60),
    st.integers(1, 60),
    st.floats(0.05, 0.95),
)
def test_the_score_depends_on_the_class_rates_only(tp, fn, fp, tn, prevalence):
    """Doubling one class's counts changes neither (the weights undo the class sizes); a
    verdict that agrees with every grasp scores 1, whatever the rate."""
    once = at_prevalence((tp, fn, fp, tn), prevalence)
    twice = at_prevalence((2 * tp, 2 * fn, fp, tn), prevalence)
    assert np.allclose(once, twice, equal_nan=True)
    assert at_prevalence((tp + fn, 0, 0, fp + tn), prevalence) == pytest.approx((1.0, 1.0))


def test_a_sample_without_one_class_has_no_score():
    assert all(np.isnan(at_prevalence((5, 0, 0, 0), 0.78)))
