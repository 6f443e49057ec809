"""Fuzzing the public math API (issue 9, item 8): shared by tests/test_fuzz.py and
benchmarks/studies/fuzz_counts.py.

:func:`calls` is a hypothesis strategy of ``(name, thunk)`` pairs: one public call with drawn
arguments, most of them well-formed with extreme magnitudes (1e-300 ... 1e300, subnormals, -0),
some malformed (NaN, inf, wrong lengths, scalars, strings, None). :func:`outcome` runs one and
classifies it:

* ``"ok"``: returned, and every returned number is finite (documented infinities excepted:
  the -inf bounds of a force-closure margin without internal forces) and every returned
  normal / rotation is orthonormal;
* ``"typed"``: raised a drake_grasp error (GraspInputError, InfeasibleGraspError,
  InaccurateSolutionError, UndecidableGraspError);
* ``"untyped:<Type>"``: raised anything else (a defect);
* ``"silent:<what>"``: returned a NaN/inf, or a zero or non-unit normal or frame (a defect).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from hypothesis import strategies as st

import drake_grasp as dg
from drake_grasp import errors
from drake_grasp.errors import GraspInputError, InaccurateSolutionError, InfeasibleGraspError
from drake_grasp.force import point_models
from drake_grasp.mechanics import quality

#: The typed errors (UndecidableGraspError looked up by name, so that studies/fuzz_counts.py can
#: count a revision from before it existed).
TYPED = (
    GraspInputError,
    InfeasibleGraspError,
    InaccurateSolutionError,
    *tuple(getattr(errors, name) for name in ("UndecidableGraspError",) if hasattr(errors, name)),
)

EXTREMES = [0.0, -0.0, 5e-324, 1e-300, 1e-155, 1e-12, 1e-8, 1e-3, 0.025, 1.0, 1e3, 1e8]
EXTREMES += [1e12, 1e154, 1e155, 1e200, 1e300, -1e-155, -1.0, -2.0, -1e200]

moderate = st.floats(-1.0, 1.0)
finite = st.one_of(
    moderate,
    st.sampled_from(EXTREMES),
    st.floats(allow_nan=False, allow_infinity=False),
)
nasty = st.one_of(finite, st.just(math.nan), st.just(math.inf), st.just(-math.inf))


def mostly(good: st.SearchStrategy, bad: st.SearchStrategy) -> st.SearchStrategy:
    """``good`` three times in four (so that deep code paths are reached), else ``bad``."""
    return st.sampled_from([True, True, True, False]).flatmap(lambda ok: good if ok else bad)


def vectors(size: int) -> st.SearchStrategy:
    """Mostly well-shaped ``size``-vectors (moderate or extreme floats); sometimes NaN/inf or
    the wrong shape or type."""
    good = st.lists(moderate, min_size=size, max_size=size) | st.lists(
        finite, min_size=size, max_size=size
    )
    bad = st.one_of(
        st.lists(nasty, min_size=size, max_size=size),
        st.lists(finite, min_size=0, max_size=6),
        finite,
        st.sampled_from([None, "abc", [[1.0, 2.0, 3.0]], True]),
    )
    return st.sampled_from([True, True, True, False]).flatmap(lambda ok: good if ok else bad)


positive = mostly(st.floats(1e-3, 1.0) | st.sampled_from([x for x in EXTREMES if x > 0]), nasty)
coefficient = mostly(st.floats(0.0, 2.0), nasty)
models = st.sampled_from(["soft_finger", "point_with_friction", "frictionless", "bogus"])


@st.composite
def shapes(draw):
    kind = draw(st.sampled_from(["box", "sphere", "ellipsoid", "polyhedron", "prism"]))
    if kind == "box":
        return dg.Box(draw(st.one_of(positive, vectors(3))))
    if kind == "sphere":
        return dg.Sphere(draw(positive))
    if kind == "ellipsoid":
        return dg.Ellipsoid(draw(st.one_of(positive, vectors(3))))
    if kind == "prism":
        return dg.ConvexPolyhedron.hexagonal_prism(draw(positive), draw(positive), draw(nasty))
    scale = draw(positive)
    seed = draw(st.integers(0, 2**16))
    count = draw(st.integers(3, 12))
    points = np.random.default_rng(seed).normal(size=(count, 3)) * scale
    return dg.ConvexPolyhedron(points)


@st.composite
def points(draw):
    shape_of = draw(st.sampled_from(["one", "many"]))
    if shape_of == "one":
        return draw(vectors(3))
    return draw(st.lists(st.lists(finite, min_size=3, max_size=3), min_size=0, max_size=4))


three = st.lists(moderate, min_size=3, max_size=3) | st.lists(finite, min_size=3, max_size=3)


@st.composite
def contacts(draw):
    tangent = draw(mostly(st.none(), vectors(3)))
    model = draw(mostly(st.sampled_from(["soft_finger", "point_with_friction"]), models))
    return dg.Contact(
        draw(mostly(three, vectors(3))), draw(mostly(three, vectors(3))), model, tangent
    )


@st.composite
def grasps(draw):
    items = draw(st.lists(contacts(), min_size=1, max_size=4))
    com = draw(st.one_of(st.just((0.0, 0.0, 0.0)), vectors(3)))
    return dg.Grasp(items, draw(coefficient), draw(coefficient), com)


def _thunk(function, *args, **kwargs):
    return lambda: function(*args, **kwargs)


@st.composite
def calls(draw):
    """One public call as (name, thunk); building the arguments may itself raise (recorded
    as the outcome of the constructor)."""
    family = draw(
        st.sampled_from(
            [
                "shape",
                "contact",
                "wrench",
                "grasp",
                "quality",
                "force",
                "optimizer",
                "cone",
                "point_models",
            ]
        )
    )
    try:
        if family == "shape":
            shape = draw(shapes())
            method = draw(
                st.sampled_from(
                    [
                        "project",
                        "signed_distance",
                        "normal",
                        "tangent_frame",
                        "curvature",
                        "surface_frame",
                        "sample_surface",
                        "characteristic_length",
                    ]
                )
            )
            if method == "sample_surface":
                n = draw(st.integers(-1, 5))
                return f"{type(shape).__name__}.sample_surface", _thunk(shape.sample_surface, n, 0)
            if method == "characteristic_length":
                return f"{type(shape).__name__}.length", lambda: shape.characteristic_length
            return f"{type(shape).__name__}.{method}", _thunk(
                getattr(shape, method), draw(points())
            )
        if family == "contact":
            contact = draw(contacts())
            return "Contact", lambda: contact.rotation
        if family == "wrench":
            contact = draw(contacts())
            return "Contact.wrench", _thunk(
                contact.wrench, draw(vectors(contact.num_components)), draw(vectors(3))
            )
        if family == "grasp":
            grasp = draw(grasps())
            return "Grasp.grasp_matrix", grasp.grasp_matrix
        if family == "quality":
            grasp = draw(grasps())
            name = draw(
                st.sampled_from(
                    [
                        "minimum_singular_value",
                        "ellipsoid_volume",
                        "isotropy_index",
                        "centroid_distance",
                        "is_force_closure",
                        "epsilon_metric",
                        "force_closure_margin",
                        "singular_values",
                    ]
                )
            )
            return name, _thunk(getattr(dg, name), grasp)
        if family in ("force", "optimizer"):
            grasp = draw(grasps())
            wrench = draw(st.one_of(vectors(6), st.lists(finite, min_size=6, max_size=6)))
            cone = draw(st.sampled_from(["lorentz", "pyramid"]))
            objective = draw(st.sampled_from(["seed", "l2", "normal_sum"]))
            edges = draw(st.sampled_from([3, 4, 8, 2, 8.0]))
            if family == "force":
                return "optimize_grasp_forces", _thunk(
                    dg.optimize_grasp_forces,
                    grasp,
                    wrench,
                    cone=cone,
                    edges=edges,
                    objective=objective,
                )
            options = draw(
                st.sampled_from(
                    [
                        None,
                        {"max_iter": 50},
                        {"bogus_option": 1},
                        {"max_iter": "x"},
                        {"tol_feas": 1e-9},
                        {1: 2},
                    ]
                )
            )
            return "GraspForceOptimizer", lambda: dg.GraspForceOptimizer(
                grasp.num_contacts,
                grasp.models,
                cone=cone,
                objective=objective,
                solver_options=options,
            ).solve(grasp, wrench)
        if family == "point_models":
            from types import SimpleNamespace

            fingers = []
            for side in (1.0, -1.0):
                count = draw(st.integers(1, 3))
                fingers.append(
                    SimpleNamespace(
                        positions=draw(
                            mostly(
                                st.just([[side * 0.025, 0.004 * k, 0.0] for k in range(count)]),
                                st.lists(vectors(3), min_size=count, max_size=count),
                            )
                        ),
                        normals=draw(mostly(st.just([[side, 0.0, 0.0]] * count), vectors(3))),
                        normal_forces=draw(
                            st.lists(
                                mostly(st.floats(0.0, 100.0), nasty), min_size=count, max_size=count
                            )
                        ),
                    )
                )
            wrench = draw(mostly(st.just([0.0, 0.0, -19.62, 0.0, 0.0, 0.0]), vectors(6)))
            friction = draw(coefficient)
            if draw(st.booleans()):
                return "optimize_pad_forces", _thunk(
                    point_models.optimize_pad_forces, fingers, wrench, friction
                )
            return "optimize_point_forces", _thunk(
                point_models.optimize_point_forces, fingers, wrench, friction
            )
        # cones
        name = draw(st.sampled_from(["cone_violation", "pyramid_violation", "pyramid_edges"]))
        from drake_grasp.mechanics import cones

        if name == "pyramid_edges":
            return name, _thunk(cones.pyramid_edges, draw(coefficient), draw(st.integers(-1, 40)))
        components = draw(st.one_of(vectors(4), vectors(3), vectors(1)))
        if name == "cone_violation":
            return name, _thunk(
                cones.cone_violation, components, draw(coefficient), draw(coefficient)
            )
        return name, _thunk(
            cones.pyramid_violation, components, draw(coefficient), 8, draw(coefficient)
        )
    except Exception as exc:  # raised while BUILDING the arguments (a constructor)
        return f"{family} (constructor)", _raiser(exc)


def _raiser(error):
    def thunk():
        raise error

    return thunk


def _leaves(value, path="result"):
    """Every number, array and unit-vector claim in a returned value, as (path, value)."""
    if isinstance(value, np.ndarray | float | int | np.floating | np.integer):
        yield path, value
    elif isinstance(value, tuple | list):
        for index, item in enumerate(value):
            yield from _leaves(item, f"{path}[{index}]")
    elif dataclasses.is_dataclass(value):
        for field in dataclasses.fields(value):
            yield from _leaves(getattr(value, field.name), f"{path}.{field.name}")


def outcome(name: str, thunk) -> str:
    """Run one call and classify it (see the module docstring)."""
    try:
        value = thunk()
    except TYPED:
        return "typed"
    except Exception as exc:
        return f"untyped:{type(exc).__name__}:{name}"
    if isinstance(value, bool | np.bool_ | type(None)):
        return "ok"
    margin = isinstance(value, quality.ForceClosureMargin)
    for path, leaf in _leaves(value):
        array = np.asarray(leaf, dtype=float)
        if margin and path in ("result.lower", "result.upper") and value.forces is None:
            if not (np.isneginf(array) or np.isfinite(array)):
                return f"silent:nan:{name}"
            continue
        if not np.all(np.isfinite(array)):
            return f"silent:nonfinite:{name}"
    # Unit normals and orthonormal frames.
    if name.endswith(".normal"):
        norms = np.linalg.norm(np.atleast_2d(value), axis=1)
        if norms.size and np.abs(norms - 1.0).max() > 1e-9:
            return f"silent:nonunit:{name}"
    if name.endswith(".tangent_frame"):
        t1, t2 = (np.atleast_2d(v) for v in value)
        for t in (t1, t2):
            if t.size and np.abs(np.linalg.norm(t, axis=1) - 1.0).max() > 1e-9:
                return f"silent:nonunit:{name}"
    if name == "Contact":
        if np.abs(value.T @ value - np.eye(3)).max() > 1e-9:
            return f"silent:nonorthonormal:{name}"
    return "ok"
