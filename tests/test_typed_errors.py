"""Issue 9, item 5: no untyped exceptions and no silent NaN from shapes, contacts, grasps and
the force optimiser: each reproducer either works to full precision or raises
GraspInputError naming the value."""

from __future__ import annotations

import math

import numpy as np
import pytest

from drake_grasp import (
    Box,
    Contact,
    Ellipsoid,
    Grasp,
    GraspForceOptimizer,
    Sphere,
    optimize_grasp_forces,
)
from drake_grasp.errors import GraspInputError
from drake_grasp.mechanics.cones import cone_violation

R2 = 1.0 / math.sqrt(2.0)


def test_a_1e_minus_8_box_is_a_box():
    # np.isclose's absolute 1e-8 tolerance merged all six faces (a ValueError from numpy).
    box = Box(1e-8)
    assert [len(face.vertex_indices) for face in box.faces] == [4] * 6
    np.testing.assert_array_equal(box.project([0.1, 0.0, 0.0]), [5e-9, 0.0, 0.0])
    np.testing.assert_array_equal(box.normal([0.0, 0.0, -1.0]), [0.0, 0.0, -1.0])


@pytest.mark.parametrize(
    ("build", "name"),
    [
        (lambda: Box([1e200, 1, 1]), "size"),
        (lambda: Box(1e200), "size"),  # sample_surface had NaN probabilities
        (lambda: Sphere(1e155), "radius"),  # OverflowError
        (lambda: Sphere(1e-155), "radius"),  # normals came out [0, 0, 0]
        (lambda: Ellipsoid([1e155] * 3), "radii"),  # OverflowError
        (lambda: Ellipsoid([1e200, 1, 1]), "radii"),  # project gave NaN
    ],
)
def test_sizes_outside_a_nanometre_to_a_million_km_are_refused(build, name):
    with pytest.raises(GraspInputError, match=name):
        build()


def test_sphere_normals_to_full_precision_far_and_near():
    sphere = Sphere(0.05)
    # Squared norms under- or overflowed: [1e11, 0, 1e11] is fine now, [0, 1e-200, 0] is not
    # the centre (its squared norm 1e-400 underflowed to 0, and the centre rule gave +x).
    np.testing.assert_allclose(sphere.normal([1e11, 0.0, 1e11]), [R2, 0.0, R2], rtol=1e-15)
    np.testing.assert_array_equal(sphere.normal([0.0, 1e-200, 0.0]), [0.0, 1.0, 0.0])
    np.testing.assert_allclose(sphere.project([0.0, -1e-200, 0.0]), [0.0, -0.05, 0.0], rtol=1e-15)
    with pytest.raises(GraspInputError, match="coordinates"):
        sphere.normal([1e154, 0.0, 1e154])  # beyond 1e12 m: NaN before


def test_huge_and_tiny_tangents_and_normals_normalise_before_squaring():
    contact = Contact([0.0, 0.0, 0.0], [0.0, 0.0, 1.0], tangent=[1e200, 0.0, 1e200])
    # The tangent's normal component is removed: t1 = +x, t2 = (-n) x t1 = -y.
    np.testing.assert_array_equal(contact.rotation, [[0, 1, 0], [0, 0, -1], [-1, 0, 0]])
    tiny = Contact([0.0, 0.0, 0.0], [0.0, 1e-300, 0.0])
    np.testing.assert_array_equal(tiny.normal, [0.0, 1.0, 0.0])
    with pytest.raises(GraspInputError, match="tangent"):
        Contact([0.0, 0.0, 0.0], [0.0, 0.0, 1.0], tangent=[0.0, 0.0, 0.0])


def test_contact_wrench_checks_the_centre_of_mass_and_overflow():
    contact = Contact([0.01, 0.0, 0.0], [1.0, 0.0, 0.0], model="point_with_friction")
    with pytest.raises(GraspInputError, match="center_of_mass"):
        contact.wrench([1.0, 0.0, 0.0], [0.0, 0.0])  # numpy broadcast ValueError before
    with pytest.raises(GraspInputError, match="overflows"):
        contact.wrench([1e308, 1e308, 0.0], [0.0, 1e11, 0.0])
    # By hand: f_n = 2 pushes along -x at (0.01, 0, 0); about (0, 0.01, 0) the torque is
    # r x f = (0.01, -0.01, 0) x (-2, 0, 0) = (0, 0, -0.02).
    np.testing.assert_allclose(
        contact.wrench([2.0, 0.0, 0.0], [0.0, 0.01, 0.0]), [-2, 0, 0, 0, 0, -0.02], atol=1e-17
    )


def test_grasp_refuses_nan_centre_of_mass_and_absurd_friction():
    contacts = [Contact([0.025, 0, 0], [1, 0, 0]), Contact([-0.025, 0, 0], [-1, 0, 0])]
    with pytest.raises(GraspInputError, match="center_of_mass"):
        Grasp(contacts, 0.3, center_of_mass=[math.nan, 0, 0])
    with pytest.raises(GraspInputError, match="friction"):
        Grasp(contacts, 1e300)  # gamma / L overflowed inside the scaled program
    with pytest.raises(GraspInputError, match="coordinates"):
        Contact([1e13, 0, 0], [1, 0, 0])


def test_unknown_solver_options_fail_at_construction():
    with pytest.raises(GraspInputError, match="bogus_option"):
        GraspForceOptimizer(2, solver_options={"bogus_option": 1})
    with pytest.raises(GraspInputError, match="max_iter"):
        GraspForceOptimizer(2, solver_options={"max_iter": "x"})
    assert GraspForceOptimizer(2, solver_options={"max_iter": 50}).num_contacts == 2


def test_wrench_entries_beyond_1e100_are_refused():
    grasp = Grasp([Contact([0.025, 0, 0], [1, 0, 0]), Contact([-0.025, 0, 0], [-1, 0, 0])], 0.3)
    with pytest.raises(GraspInputError, match="external_wrench"):
        optimize_grasp_forces(grasp, [0, 0, -1e200, 0, 0, 0])
    with pytest.raises(GraspInputError, match="external_wrench"):
        optimize_grasp_forces(grasp, np.array([0, 0, 0, 1e300, 0, 0]))  # aborted Drake before


def test_cone_violation_overflow_is_typed():
    with pytest.raises(GraspInputError, match="overflows"):
        cone_violation([-1e308, 1e308, 1e308], 2.0)
    assert cone_violation([1.0, 3.0, 4.0], 1.0) == 4.0  # ||(3, 4)|| - 1 * 1


def _pads(force_0=10.0):
    from types import SimpleNamespace

    corners = [(y, z) for y in (-0.005, 0.005) for z in (-0.005, 0.005)]
    return [
        SimpleNamespace(
            positions=[[side * 0.025, y, z] for y, z in corners],
            normals=[[side, 0.0, 0.0]] * 4,
            normal_forces=[force_0, 10.0, 10.0, 10.0],
        )
        for side in (1.0, -1.0)
    ]


@pytest.mark.parametrize(
    "wrench", [[math.nan, 0, 0, 0, 0, 0], 3.0, [0, 0, -19.62, 0, 0], [0, 0, 1e200, 0, 0, 0]]
)
def test_point_and_pad_models_check_the_wrench(wrench):
    from drake_grasp.force.point_models import optimize_pad_forces, optimize_point_forces

    with pytest.raises(GraspInputError, match="external_wrench"):
        optimize_pad_forces(_pads(), wrench, 0.33)  # linprog's / numpy's ValueError before
    with pytest.raises(GraspInputError, match="external_wrench"):
        optimize_point_forces(_pads(), wrench, 0.33)


def test_pad_model_by_hand_and_nan_point_forces():
    from drake_grasp.force.point_models import optimize_pad_forces

    # Equal shares on both pads, centred: each finger needs m g / (2 mu) = 29.727 N.
    forces = optimize_pad_forces(_pads(), [0, 0, -19.62, 0, 0, 0], 0.33)
    np.testing.assert_allclose(forces, 19.62 / (2 * 0.33), rtol=1e-9)
    with pytest.raises(GraspInputError, match="finger 0 normal_forces"):
        optimize_pad_forces(_pads(math.nan), [0, 0, -19.62, 0, 0, 0], 0.33)  # was dropped


def test_subnormal_loads_do_not_reach_drake_as_nan():
    # A 5e-324 N load once made the torque rows' unit F L underflow to 0: 0/0 in the
    # equilibrium's right-hand side, and Drake aborts the process on a non-finite bound.
    grasp = Grasp([Contact([0.025, 0, 0], [1, 0, 0]), Contact([-0.025, 0, 0], [-1, 0, 0])], 0.3)
    for wrench in ([5e-324, 0, 0, 0, 0, 0], [0, 0, 0, 5e-324, 0, 0]):
        solution = optimize_grasp_forces(grasp, wrench, objective="l2")
        assert np.isfinite(solution.stacked_forces).all()
        assert np.abs(solution.stacked_forces).max() < 1e-150
