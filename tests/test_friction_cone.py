"""Specifications for drake_grasp.mechanics.cones: exact cones (2.3, 2.4), pyramids (2.5-2.9)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drake_grasp.errors import GraspInputError
from drake_grasp.mechanics.cones import (
    check_edges,
    cone_violation,
    pyramid_edges,
    pyramid_matrix,
    pyramid_violation,
)

frictions = st.floats(0.0, 2.0, allow_nan=False)
edge_counts = st.integers(3, 64)


def test_pyramid_edges_for_four_edges_exactly():
    # (2.5) with the normal first: [1, mu cos(2 pi (j-1)/4), mu sin(2 pi (j-1)/4)], j = 1..4.
    mu = 0.33
    expected = np.array([[1, 1, 1, 1], [mu, 0, -mu, 0], [0, mu, 0, -mu]])
    np.testing.assert_allclose(pyramid_edges(mu, 4), expected, atol=1e-15)


@settings(max_examples=40, deadline=None)
@given(mu=frictions, s=edge_counts)
def test_pyramid_edges_lie_on_the_exact_cone_surface(mu, s):
    edges = pyramid_edges(mu, s)
    assert edges.shape == (3, s)
    np.testing.assert_allclose(edges[0], 1.0)
    np.testing.assert_allclose(np.linalg.norm(edges[1:], axis=0), mu * edges[0], atol=1e-12)
    assert max(cone_violation(edge, mu) for edge in edges.T) <= 1e-12


def test_doubling_the_edges_keeps_the_old_edges():
    coarse, fine = pyramid_edges(0.5, 8), pyramid_edges(0.5, 16)
    np.testing.assert_allclose(fine[:, ::2], coarse, atol=1e-15)


def test_pyramid_matrix_is_block_diagonal_4_10():
    block = pyramid_edges(0.4, 5)
    F = pyramid_matrix(0.4, 5, 3)
    assert F.shape == (9, 15)
    for i in range(3):
        for j in range(3):
            expected = block if i == j else np.zeros((3, 5))
            np.testing.assert_array_equal(F[3 * i : 3 * i + 3, 5 * j : 5 * j + 5], expected)


def test_cone_violation_hand_cases():
    # ||f_t|| = 0.5 exactly.
    assert cone_violation([1.0, 0.3, 0.4], 0.5) == pytest.approx(0.0, abs=1e-15)
    assert cone_violation([1.0, 0.3, 0.4], 0.4) == pytest.approx(0.1)
    assert cone_violation([-2.0], 0.5) == pytest.approx(2.0)  # frictionless, pulling
    assert cone_violation([3.0], 0.0) == 0.0
    # Soft finger: |tau| <= gamma f_n.
    assert cone_violation([1.0, 0.0, 0.0, 0.05], 0.5, 0.1) == 0.0
    assert cone_violation([1.0, 0.0, 0.0, -0.25], 0.5, 0.1) == pytest.approx(0.15)
    # The worst of the constraints.
    assert cone_violation([1.0, 0.6, 0.8, 0.3], 0.5, 0.1) == pytest.approx(0.5)


def test_pyramid_violation_hand_cases():
    mu, s = 0.5, 4
    inradius = mu * np.cos(np.pi / s)
    # A tangential force along a facet's normal (angle pi/4) reaches the facet at the inradius.
    direction = np.array([np.cos(np.pi / 4), np.sin(np.pi / 4)])
    on_facet = np.concatenate([[1.0], inradius * direction])
    assert pyramid_violation(on_facet, mu, s) == pytest.approx(0.0, abs=1e-15)
    # On the exact cone there, but outside the inscribed pyramid by mu (1 - cos(pi/s)).
    on_cone = np.concatenate([[1.0], mu * direction])
    assert cone_violation(on_cone, mu) == pytest.approx(0.0, abs=1e-15)
    assert pyramid_violation(on_cone, mu, s) == pytest.approx(mu * (1 - np.cos(np.pi / s)))
    # Torsion and a negative normal force are checked as for the exact cone.
    assert pyramid_violation([1.0, 0.0, 0.0, 0.3], mu, s, 0.1) == pytest.approx(0.2)
    assert pyramid_violation([-1.0, 0.0, 0.0], mu, s) == pytest.approx(1.0)


@settings(max_examples=40, deadline=None)
@given(
    mu=st.floats(0.05, 2.0),
    s=edge_counts,
    weights=st.lists(st.floats(0.0, 10.0), min_size=64, max_size=64),
)
def test_conic_combinations_of_edges_are_inside_pyramid_and_cone(mu, s, weights):
    f = pyramid_edges(mu, s) @ np.array(weights[:s])  # (2.9)
    scale = 1.0 + abs(f[0])
    assert pyramid_violation(f, mu, s) <= 1e-12 * scale
    assert cone_violation(f, mu) <= 1e-12 * scale


@settings(max_examples=60, deadline=None)
@given(
    mu=st.floats(0.05, 2.0),
    s=edge_counts,
    f=st.tuples(st.floats(0, 1), st.floats(-2, 2), st.floats(-2, 2)),
)
def test_pyramid_is_inscribed_in_the_cone(mu, s, f):
    if pyramid_violation(f, mu, s) == 0.0:
        assert cone_violation(f, mu) <= 1e-12
    # And the cone shrunk by cos(pi/s) (the pyramid's incircle) is inside the pyramid.
    if cone_violation(f, mu * np.cos(np.pi / s)) == 0.0:
        assert pyramid_violation(f, mu, s) <= 1e-12


@pytest.mark.parametrize("edges", [2, 0, -4, 3.0, "8", True, None])
def test_bad_edge_counts_are_rejected_by_value(edges):
    with pytest.raises(GraspInputError, match="edges"):
        check_edges(edges)
    with pytest.raises(GraspInputError, match="edges"):
        pyramid_edges(0.3, edges)


def test_numpy_integer_edges_and_bad_friction():
    assert check_edges(np.int64(16)) == 16
    with pytest.raises(GraspInputError, match="friction"):
        pyramid_edges(-0.1, 4)
    with pytest.raises(GraspInputError, match="friction"):
        pyramid_edges(np.nan, 4)


@pytest.mark.parametrize("count", [-1, 2.0, True, None])
def test_pyramid_matrix_rejects_bad_contact_counts(count):
    with pytest.raises(GraspInputError, match="num_contacts"):
        pyramid_matrix(0.3, 4, count)


def test_pyramid_matrix_for_no_friction_contacts_is_empty():
    assert pyramid_matrix(0.3, 4, 0).shape == (0, 0)


@pytest.mark.parametrize("function", [cone_violation, lambda f, mu: pyramid_violation(f, mu, 8)])
def test_violations_reject_malformed_components_and_friction(function):
    with pytest.raises(GraspInputError, match="components"):
        function([1.0, 0.0], 0.3)
    with pytest.raises(GraspInputError, match="components"):
        function([1.0, np.nan, 0.0], 0.3)
    with pytest.raises(GraspInputError, match="friction"):
        function([1.0, 0.0, 0.0], -0.3)
