"""Specifications for drake_grasp.mechanics.grasp: the grasp matrix G = G~ B (2.13-2.22)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from drake_grasp.errors import GraspInputError
from drake_grasp.mechanics.contact import Contact, ContactModel
from drake_grasp.mechanics.grasp import Grasp, grasp_matrix_from_partials, hat, partial_grasp_matrix

coordinate = st.floats(-1.0, 1.0, allow_nan=False)
vector3 = st.tuples(coordinate, coordinate, coordinate).map(np.array)
models = st.sampled_from(list(ContactModel))


@st.composite
def contacts(draw):
    normal = draw(vector3)
    assume(np.linalg.norm(normal) > 1e-3)
    return Contact(0.1 * draw(vector3), normal, draw(models))


@settings(max_examples=40, deadline=None)
@given(a=vector3, b=vector3)
def test_hat_is_the_cross_product_matrix(a, b):
    np.testing.assert_allclose(hat(a) @ b, np.cross(a, b), atol=1e-15)
    np.testing.assert_array_equal(hat(a), -hat(a).T)


@settings(max_examples=40, deadline=None)
@given(
    grasp_contacts=st.lists(contacts(), min_size=1, max_size=5),
    center=vector3,
    data=st.data(),
)
def test_grasp_matrix_times_forces_is_the_sum_of_contact_wrenches(grasp_contacts, center, data):
    grasp = Grasp(grasp_contacts, friction=0.5, torsional_friction=0.1, center_of_mass=center)
    f = np.array(
        data.draw(
            st.lists(
                st.floats(-10, 10, allow_nan=False),
                min_size=grasp.num_components,
                max_size=grasp.num_components,
            )
        )
    )
    expected = sum(
        contact.wrench(components, center)
        for contact, components in zip(grasp.contacts, grasp.split_forces(f))
    )
    G = grasp.grasp_matrix()
    assert G.shape == (6, grasp.num_components)
    np.testing.assert_allclose(G @ f, expected, atol=1e-12)


def test_grasp_matrix_hand_worked_antipodal_soft_fingers():
    a = 0.025
    c1 = Contact([-a, 0, 0], [-1, 0, 0], tangent=[0, 1, 0])  # R = [x, y, z] = I
    c2 = Contact([a, 0, 0], [1, 0, 0], tangent=[0, 1, 0])  # R = [-x, y, -z]
    G = Grasp([c1, c2], friction=0.33, torsional_friction=0.2).grasp_matrix()
    # Column j is [force; p x force (+ torsion axis)] of unit component j.
    expected = np.array(
        [
            [1, 0, 0, 0, 0, 0],
            [0, 1, 0, 0, 0, -a],
            [0, 0, 1, 0, a, 0],
            [0, 0, 0, 1, 0, 0],
            [-1, 0, 0, 0, 0, 0],
            [0, 1, 0, 0, 0, a],
            [0, 0, -1, 0, a, 0],
            [0, 0, 0, -1, 0, 0],
        ],
        dtype=float,
    ).T
    np.testing.assert_allclose(G, expected, atol=1e-15)
    # Squeezing with equal normal forces is an internal force (G f = 0).
    np.testing.assert_allclose(G @ [5, 0, 0, 0, 5, 0, 0, 0], 0.0, atol=1e-15)


@settings(max_examples=30, deadline=None)
@given(contact=contacts(), center=vector3, wrench=st.lists(coordinate, min_size=6, max_size=6))
def test_partial_grasp_matrix_2_14_transforms_a_contact_wrench(contact, center, wrench):
    f, tau = np.array(wrench[:3]), np.array(wrench[3:])
    R = contact.rotation
    expected = np.concatenate([R @ f, np.cross(contact.position - center, R @ f) + R @ tau])
    np.testing.assert_allclose(
        partial_grasp_matrix(contact, center) @ np.concatenate([f, tau]), expected, atol=1e-12
    )


def test_component_bookkeeping_for_mixed_models():
    grasp = Grasp(
        [
            Contact([0, 0, 0], [0, 0, 1], ContactModel.FRICTIONLESS),
            Contact([1, 0, 0], [1, 0, 0], ContactModel.SOFT_FINGER),
            Contact([0, 1, 0], [0, 1, 0], ContactModel.POINT_WITH_FRICTION),
        ],
        friction=0.4,
    )
    assert grasp.num_contacts == 3
    assert grasp.num_components == 8
    assert grasp.component_slices == [slice(0, 1), slice(1, 5), slice(5, 8)]
    parts = grasp.split_forces(np.arange(8.0))
    assert [p.tolist() for p in parts] == [[0.0], [1.0, 2.0, 3.0, 4.0], [5.0, 6.0, 7.0]]
    assert grasp.models == (
        ContactModel.FRICTIONLESS,
        ContactModel.SOFT_FINGER,
        ContactModel.POINT_WITH_FRICTION,
    )


def test_center_of_mass_is_the_moment_reference():
    positions = np.array([[0.1, 0.0, 0.0], [-0.1, 0.02, 0.0], [0.0, 0.0, 0.1]])
    normals = np.array([[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    com = np.array([0.01, -0.02, 0.03])
    shifted = Grasp.from_arrays(positions, normals, 0.3, 0.1, center_of_mass=com)
    moved = Grasp.from_arrays(positions - com, normals, 0.3, 0.1)
    np.testing.assert_allclose(shifted.grasp_matrix(), moved.grasp_matrix(), atol=1e-15)


def test_from_arrays_builds_contacts_of_one_model():
    grasp = Grasp.from_arrays(
        [[0, 0, 0], [1, 0, 0]], [[0, 0, 2], [0, 0, 1]], 0.5, model=ContactModel.FRICTIONLESS
    )
    assert grasp.num_components == 2
    np.testing.assert_allclose(grasp.normals, [[0, 0, 1], [0, 0, 1]])
    np.testing.assert_allclose(grasp.positions, [[0, 0, 0], [1, 0, 0]])


@pytest.mark.parametrize(
    ("args", "match"),
    [
        (([], 0.3), "at least one contact"),
        ((["not a contact"], 0.3), r"contacts\[0\]"),
        ((None, 0.3), "contacts"),
        (("cc", 0.3), r"contacts\[0\]"),
        (([Contact([0, 0, 0], [0, 0, 1])], -0.1), "friction"),
        (([Contact([0, 0, 0], [0, 0, 1])], np.nan), "friction"),
        (([Contact([0, 0, 0], [0, 0, 1])], 0.3, -1.0), "torsional_friction"),
        (([Contact([0, 0, 0], [0, 0, 1])], 0.3, 0.0, [0, 0]), "center_of_mass"),
        (([Contact([0, 0, 0], [0, 0, 1])], 0.3, 0.0, [0, 0, np.inf]), "center_of_mass"),
    ],
)
def test_bad_grasp_input_names_the_value(args, match):
    with pytest.raises(GraspInputError, match=match):
        Grasp(*args)


def test_from_arrays_rejects_mismatched_or_malformed_arrays():
    with pytest.raises(GraspInputError, match="same length"):
        Grasp.from_arrays([[0, 0, 0], [1, 0, 0]], [[0, 0, 1]], 0.3)
    with pytest.raises(GraspInputError, match="positions"):
        Grasp.from_arrays([[0, 0]], [[0, 0, 1]], 0.3)
    with pytest.raises(GraspInputError, match=r"normals\[0\]"):
        Grasp.from_arrays([[0, 0, 0]], [[0, 0, 0]], 0.3)


def test_split_forces_rejects_the_wrong_length():
    grasp = Grasp.from_arrays([[0, 0, 0]], [[0, 0, 1]], 0.3)
    with pytest.raises(GraspInputError, match="stacked forces"):
        grasp.split_forces(np.zeros(3))


@pytest.mark.slow
@settings(max_examples=50, deadline=None)
@given(
    data=st.lists(
        st.tuples(vector3, vector3.filter(lambda n: np.linalg.norm(n) > 0.1), models),
        min_size=1,
        max_size=4,
    ),
    com=vector3,
)
def test_grasp_matrix_equals_the_product_of_partial_grasp_matrices(data, com):
    """The fast column-wise G is the literal G~ B of (2.14), (2.19), (2.22)."""
    grasp = Grasp([Contact(p, n, m) for p, n, m in data], 0.5, 0.1, com)
    np.testing.assert_allclose(grasp.grasp_matrix(), grasp_matrix_from_partials(grasp), atol=1e-15)
