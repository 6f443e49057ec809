"""Specifications for drake_grasp.mechanics.contact: models, selection matrices (Fig. 2.3),
frames."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from drake_grasp.errors import GraspInputError
from drake_grasp.mechanics.contact import (
    Contact,
    ContactModel,
    contact_rotation,
    default_tangent,
    selection_matrix,
)

coordinate = st.floats(-1.0, 1.0, allow_nan=False)
vector3 = st.tuples(coordinate, coordinate, coordinate).map(np.array)


def test_num_components_per_model():
    assert ContactModel.FRICTIONLESS.num_components == 1
    assert ContactModel.POINT_WITH_FRICTION.num_components == 3
    assert ContactModel.SOFT_FINGER.num_components == 4


def test_selection_matrices_are_fig_2_3_with_the_normal_first():
    # Fig. 2.3 selects f_z; f_x, f_y, f_z; f_x, f_y, f_z, tau_z with the normal along z. With
    # the normal as the contact frame's x axis the same bases select rows 1, 1-3, 1-4.
    frictionless = np.array([[1, 0, 0, 0, 0, 0]]).T
    point = np.array([[1, 0, 0, 0, 0, 0], [0, 1, 0, 0, 0, 0], [0, 0, 1, 0, 0, 0]]).T
    soft = np.array(
        [[1, 0, 0, 0, 0, 0], [0, 1, 0, 0, 0, 0], [0, 0, 1, 0, 0, 0], [0, 0, 0, 1, 0, 0]]
    ).T
    np.testing.assert_array_equal(selection_matrix(ContactModel.FRICTIONLESS), frictionless)
    np.testing.assert_array_equal(selection_matrix(ContactModel.POINT_WITH_FRICTION), point)
    np.testing.assert_array_equal(selection_matrix(ContactModel.SOFT_FINGER), soft)
    # The enum's string values are accepted too.
    np.testing.assert_array_equal(selection_matrix("soft_finger"), soft)


def test_unknown_model_is_rejected_by_name():
    with pytest.raises(GraspInputError, match="sticky"):
        selection_matrix("sticky")
    with pytest.raises(GraspInputError, match="sticky"):
        Contact([0, 0, 0], [0, 0, 1], "sticky")


@pytest.mark.slow
@settings(max_examples=60, deadline=None)
@given(normal=vector3, tangent=vector3, use_tangent=st.booleans())
def test_contact_frame_is_orthonormal_right_handed_with_x_along_minus_n(
    normal, tangent, use_tangent
):
    assume(np.linalg.norm(normal) > 1e-3)
    n = normal / np.linalg.norm(normal)
    if use_tangent:
        assume(np.linalg.norm(tangent - n * (n @ tangent)) > 1e-3)
    rotation = contact_rotation(normal, tangent if use_tangent else None)
    np.testing.assert_allclose(rotation.T @ rotation, np.eye(3), atol=1e-12)
    assert np.linalg.det(rotation) == pytest.approx(1.0, abs=1e-12)
    np.testing.assert_allclose(rotation[:, 0], -n, atol=1e-12)
    np.testing.assert_allclose(np.cross(rotation[:, 1], rotation[:, 2]), rotation[:, 0], atol=1e-12)
    if use_tangent:  # t1 is the given tangent with its normal component removed
        projected = tangent - n * (n @ tangent)
        np.testing.assert_allclose(rotation[:, 1], projected / np.linalg.norm(projected), atol=1e-9)


@settings(max_examples=40, deadline=None)
@given(normal=vector3)
def test_default_tangent_is_a_unit_vector_orthogonal_to_the_normal(normal):
    assume(np.linalg.norm(normal) > 1e-3)
    n = normal / np.linalg.norm(normal)
    t = default_tangent(n)
    assert np.linalg.norm(t) == pytest.approx(1.0)
    assert abs(t @ n) < 1e-12


def test_contact_normalises_the_normal_and_keeps_the_tangent():
    contact = Contact([0.1, 0.0, 0.0], [2.0, 0.0, 0.0], tangent=[0.0, 3.0, 1.0])
    np.testing.assert_allclose(contact.normal, [1.0, 0.0, 0.0])
    np.testing.assert_allclose(contact.tangent, np.array([0.0, 3.0, 1.0]) / np.sqrt(10.0))
    np.testing.assert_allclose(contact.rotation[:, 1], contact.tangent)
    assert contact.model is ContactModel.SOFT_FINGER
    assert contact.num_components == 4


def test_soft_finger_wrench_hand_worked():
    # p = (a, 0, 0), n = +x, t1 = +y: R_OC = [-x, y, -x cross y = -z].
    a, fn, ft1, ft2, tau = 0.03, 2.0, 0.3, -0.4, 0.05
    contact = Contact([a, 0, 0], [1, 0, 0], ContactModel.SOFT_FINGER, tangent=[0, 1, 0])
    np.testing.assert_allclose(contact.rotation, [[-1, 0, 0], [0, 1, 0], [0, 0, -1]])
    # force = fn(-x) + ft1 y + ft2(-z); torque = p x force + tau(-x).
    expected = [-fn, ft1, -ft2, -tau, a * ft2, a * ft1]
    np.testing.assert_allclose(contact.wrench([fn, ft1, ft2, tau]), expected, atol=1e-15)
    # About another point c the moment arm is p - c.
    c = np.array([0.0, 0.0, 0.01])
    wrench = contact.wrench([fn, ft1, ft2, tau], center_of_mass=c)
    force = np.array(expected[:3])
    np.testing.assert_allclose(
        wrench[3:], np.cross([a, 0, -0.01], force) + np.array([-tau, 0, 0]), atol=1e-15
    )


def test_frictionless_and_point_wrenches():
    frictionless = Contact([0, 0, 0.5], [0, 0, 1], ContactModel.FRICTIONLESS)
    np.testing.assert_allclose(frictionless.wrench([3.0]), [0, 0, -3.0, 0, 0, 0], atol=1e-15)
    point = Contact([0, 0.5, 0], [0, 1, 0], ContactModel.POINT_WITH_FRICTION, tangent=[0, 0, 1])
    # R = [-y, z, -y cross z = -x]; force = (-ft2, -fn, ft1); torque = (0.5 y) x force.
    fn, ft1, ft2 = 1.0, 0.2, 0.1
    force = np.array([-ft2, -fn, ft1])
    np.testing.assert_allclose(
        point.wrench([fn, ft1, ft2]), np.concatenate([force, np.cross([0, 0.5, 0], force)])
    )


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"position": [0, 0, np.nan], "normal": [0, 0, 1]}, "position"),
        ({"position": [0, 0], "normal": [0, 0, 1]}, "position"),
        ({"position": [0, 0, 0], "normal": [0, 0, 0]}, "normal"),
        ({"position": [0, 0, 0], "normal": [0, np.inf, 1]}, "normal"),
        ({"position": [0, 0, 0], "normal": "up"}, "normal"),
        ({"position": [0, 0, 0], "normal": [0, 0, 1], "tangent": [0, 0, 5]}, "tangent"),
        ({"position": [0, 0, 0], "normal": [0, 0, 1], "tangent": [1, 0]}, "tangent"),
    ],
)
def test_bad_contact_input_names_the_value(kwargs, match):
    with pytest.raises(GraspInputError, match=match):
        Contact(**kwargs)


def test_wrench_rejects_wrong_number_of_components():
    contact = Contact([0, 0, 0], [0, 0, 1], ContactModel.POINT_WITH_FRICTION)
    with pytest.raises(GraspInputError, match="force_components"):
        contact.wrench([1.0, 0.0, 0.0, 0.0])
