"""Cross-function invariants of the grasp math (issue 20, items 9-11), checked against an
independent cvxpy formulation: shared by tests/test_fuzz_invariants.py and
benchmarks/studies/fuzz_counts.py.

:func:`random_grasp` draws a seeded grasp: 2-5 contacts (soft fingers, point contacts, a few
frictionless), a length unit L from 1e-9 m to 1e3 m, positions on a sphere, on the faces of a
cube (antipodal pairs), scattered, nearly collinear or coincident, friction from 0 to 2 and
gamma = L x [0, 0.5]. :func:`check_grasp` runs the public calls on it and returns one outcome
per call, ``"ok"``, ``"typed"`` (a drake_grasp error), ``"untyped:<Type>:<call>"`` or
``"silent:<what>:<call>"``, plus one ``"contradiction:<which>"`` per violated invariant and
``"note:<what>"`` tags (counted, not calls: e.g. a force problem refused as inaccurate):

* **scale**: ``is_force_closure`` gives the same verdict on the grasp with every length
  (positions, centre of mass, gamma) multiplied by 1e6 and by 1e-6 (both decided); the
  epsilon metric is the same to 1e-6 relative plus Qhull's resolution (1e-9 of the largest
  primitive wrench, the one ``epsilon_metric`` uses for "on the boundary");
* **epsilon**: ``epsilon_metric > EPSILON_TOLERANCE`` implies ``is_force_closure`` (the pyramid
  is inscribed in the exact cone);
* **margin**: a True verdict has an independent margin t* >= -1e-6 (cvxpy, exact Lorentz
  cones, torques over the characteristic length); a False verdict on a well-conditioned grasp
  (sigma_6 / sigma_1 of the normalised G above 1e-6) has t* <= 1e-5;
* **force**: a True verdict implies that the force program is feasible for a random wrench:
  ``optimize_grasp_forces`` (exact cone) does not raise InfeasibleGraspError, and an
  independent cvxpy SOCP of the same program is feasible;
* **residual**: every returned force solution satisfies ``G f = -w`` to 1e-6 RELATIVE to the
  load, ``max(|r_force|, |r_torque| / L) <= 1e-6 max(|w_force|, |w_torque| / L)`` with L the
  largest moment arm of a unit contact force (max over the force columns of
  ``||G[3:, j]||``), and lies in its cones to 1e-6 of the load.

Undecidable verdicts (:class:`drake_grasp.errors.UndecidableGraspError`, a typed result) are
``"typed"`` and exempt from the verdict comparisons.
"""

from __future__ import annotations

import math
import warnings

import numpy as np

import drake_grasp as dg
from drake_grasp import errors
from drake_grasp.mechanics import quality
from drake_grasp.mechanics.contact import ContactModel

TYPED = tuple(
    getattr(errors, name)
    for name in (
        "GraspInputError",
        "InfeasibleGraspError",
        "InaccurateSolutionError",
        "UndecidableGraspError",
    )
    if hasattr(errors, name)
)

#: epsilon above this must come with a True force-closure verdict.
EPSILON_TOLERANCE = 1e-6
#: Relative equilibrium and cone residual a returned force solution may have.
RESIDUAL_TOLERANCE = 1e-6

MODELS = (ContactModel.SOFT_FINGER, ContactModel.POINT_WITH_FRICTION, ContactModel.FRICTIONLESS)


def _unit(v):
    return v / np.linalg.norm(v)


def random_grasp(rng: np.random.Generator) -> dg.Grasp:
    """One seeded grasp (see the module docstring); always a valid Grasp."""
    n = int(rng.choice([2, 2, 3, 3, 4, 5]))
    length = 10.0 ** rng.uniform(-9, 3)
    layout = rng.choice(["sphere", "cube", "scatter", "collinear", "coincident", "pair"])
    if layout == "sphere":
        directions = np.array([_unit(rng.normal(size=3)) for _ in range(n)])
        positions = directions * length
        normals = directions + rng.normal(size=(n, 3)) * rng.choice([0.0, 0.05, 0.5])
    elif layout == "cube":
        faces = rng.integers(0, 6, size=n)
        faces[1] = faces[0] ^ 1  # an antipodal pair of faces
        axis, sign = faces // 2, np.where(faces % 2 == 0, 1.0, -1.0)
        positions = rng.uniform(-0.5, 0.5, size=(n, 3)) * rng.choice([1.0, 1e-3, 0.0])
        normals = np.zeros((n, 3))
        for i in range(n):
            positions[i, axis[i]] = 0.5 * sign[i]
            normals[i, axis[i]] = sign[i]
        positions *= 2.0 * length
        normals += rng.normal(size=(n, 3)) * rng.choice([0.0, 1e-6, 0.1])
    elif layout == "collinear":
        line = _unit(rng.normal(size=3))
        positions = np.outer(rng.uniform(-1, 1, size=n), line) * length
        positions += rng.normal(size=(n, 3)) * length * rng.choice([0.0, 1e-12, 1e-8, 1e-4])
        normals = rng.normal(size=(n, 3))
    elif layout == "coincident":
        positions = np.tile(rng.normal(size=3) * length, (n, 1))
        positions += rng.normal(size=(n, 3)) * length * rng.choice([0.0, 1e-10, 1e-6])
        normals = rng.normal(size=(n, 3))
    elif layout == "pair":  # two opposite fingers, possibly off the line
        d = _unit(rng.normal(size=3))
        positions = np.vstack([d, -d] + [rng.normal(size=3) for _ in range(n - 2)]) * length
        positions[:2] += rng.normal(size=(2, 3)) * length * rng.choice([0.0, 0.01, 0.3])
        normals = positions / length + rng.normal(size=(n, 3)) * rng.choice([0.0, 0.1])
    else:
        positions = rng.normal(size=(n, 3)) * length
        normals = rng.normal(size=(n, 3))
    for i in range(n):  # a zero normal is malformed input, not what this fuzzer is about
        if np.linalg.norm(normals[i]) < 1e-9:
            normals[i] = [0.0, 0.0, 1.0]
    kind = rng.choice(["soft", "point", "mixed"])
    if kind == "soft":
        models = [ContactModel.SOFT_FINGER] * n
    elif kind == "point":
        models = [ContactModel.POINT_WITH_FRICTION] * n
    else:
        models = [MODELS[int(rng.choice(3, p=[0.45, 0.45, 0.1]))] for _ in range(n)]
    mu = float(rng.choice([0.0, 1e-3, rng.uniform(0.05, 1.5), rng.uniform(0.05, 1.5), 2.0]))
    gamma = float(length * rng.choice([0.0, rng.uniform(0.0, 0.5), rng.uniform(0.0, 0.5)]))
    com = rng.normal(size=3) * length * rng.choice([0.0, 0.0, 0.1])
    contacts = [dg.Contact(p, nrm, m) for p, nrm, m in zip(positions, normals, models)]
    return dg.Grasp(contacts, mu, gamma, com)


def scaled(grasp: dg.Grasp, factor: float) -> dg.Grasp:
    """The same grasp with every length multiplied by ``factor`` (gamma is a length)."""
    contacts = [
        dg.Contact(c.position * factor, c.normal, c.model, c.rotation[:, 1]) for c in grasp.contacts
    ]
    return dg.Grasp(
        contacts,
        grasp.friction,
        grasp.torsional_friction * factor,
        grasp.center_of_mass * factor,
    )


def moment_arm(grasp: dg.Grasp) -> float:
    """L: the largest moment arm of a unit contact force, max_j ||G[3:, j]|| over the force
    columns (the characteristic length of the relative checks)."""
    G = grasp.grasp_matrix()
    columns = []
    for contact, block in zip(grasp.contacts, grasp.component_slices):
        columns += list(range(block.start, block.start + min(3, contact.num_components)))
    arm = float(np.linalg.norm(G[3:, columns], axis=0).max())
    return arm if arm > 0.0 else 1.0


def _blocks(grasp: dg.Grasp, f, length: float, t=0.0):
    """cvxpy constraints: every exact cone on the contact-frame force f (torsion in units of
    F L), shifted by t along the normal (t = 0: the cones themselves)."""
    import cvxpy as cp  # imported when used: it costs a second at collection

    mu, gamma = grasp.friction, grasp.torsional_friction / length
    constraints = []
    for contact, block in zip(grasp.contacts, grasp.component_slices):
        s = block.start
        fn = f[s] - t
        constraints.append(fn >= 0)
        if contact.model is ContactModel.FRICTIONLESS:
            continue
        if mu > 0.0:
            constraints.append(cp.SOC(mu * fn, f[s + 1 : s + 3]))
        else:
            constraints.append(f[s + 1 : s + 3] == 0)
        if contact.model is ContactModel.SOFT_FINGER:
            if gamma > 0.0:
                constraints += [f[s + 3] <= gamma * fn, -f[s + 3] <= gamma * fn]
            else:
                constraints.append(f[s + 3] == 0)
    return constraints


def normalised_matrix(grasp: dg.Grasp, length: float) -> np.ndarray:
    """G with its torque rows divided by L and its torsion columns multiplied by L."""
    G = grasp.grasp_matrix().copy()
    G[3:] /= length
    for contact, block in zip(grasp.contacts, grasp.component_slices):
        if contact.model is ContactModel.SOFT_FINGER:
            G[:, block.start + 3] *= length
    return G


def effective_conditioning(grasp: dg.Grasp, length: float) -> float:
    """sigma_6 / sigma_1 of the normalised G restricted to the components that can be
    non-zero (tangents need mu > 0, torsion gamma > 0); 0 with fewer than 6 of them."""
    G = normalised_matrix(grasp, length)
    keep = []
    for contact, block in zip(grasp.contacts, grasp.component_slices):
        keep.append(block.start)
        if contact.model is not ContactModel.FRICTIONLESS and grasp.friction > 0.0:
            keep += [block.start + 1, block.start + 2]
        if contact.model is ContactModel.SOFT_FINGER and grasp.torsional_friction > 0.0:
            keep.append(block.start + 3)
    if len(keep) < 6:
        return 0.0
    sigma = np.linalg.svd(G[:, keep], compute_uv=False)
    return float(sigma[5] / sigma[0]) if sigma[0] > 0.0 else 0.0


def cvxpy_margin(grasp: dg.Grasp) -> float | None:
    """Independent t* = max t s.t. G f = 0, sum f_n = 1, f - t e in every exact cone (the
    torque rows over L); None when cvxpy cannot decide."""
    import cvxpy as cp  # imported when used: it costs a second at collection

    length = moment_arm(grasp)
    G = normalised_matrix(grasp, length)
    f, t = cp.Variable(G.shape[1]), cp.Variable()
    normals = [block.start for block in grasp.component_slices]
    constraints = [G @ f == 0, cp.sum(f[normals]) == 1, t <= 1]
    constraints += _blocks(grasp, f, length, t)
    status = _solve(cp.Problem(cp.Maximize(t), constraints))
    if status == cp.INFEASIBLE:
        return -math.inf
    return float(t.value) if status == cp.OPTIMAL else None


def _solve(problem) -> str | None:
    """The problem's status after Clarabel, None when cvxpy raises."""
    import cvxpy as cp  # imported when used: it costs a second at collection

    try:
        with warnings.catch_warnings():  # "may be inaccurate": read from the status
            warnings.simplefilter("ignore")
            problem.solve(solver=cp.CLARABEL)
    except cp.SolverError:
        return None
    return problem.status


def cvxpy_force_feasible(grasp: dg.Grasp, wrench: np.ndarray) -> bool | None:
    """Independent feasibility of G f = -w, f in every exact cone, in units of the load and
    L; None when cvxpy cannot decide."""
    import cvxpy as cp  # imported when used: it costs a second at collection

    length = moment_arm(grasp)
    load = max(np.abs(wrench[:3]).max(), np.abs(wrench[3:]).max() / length)
    if load == 0.0:
        return True
    G = normalised_matrix(grasp, length)
    w = np.concatenate([wrench[:3], wrench[3:] / length]) / load
    f = cp.Variable(G.shape[1])
    normals = [block.start for block in grasp.component_slices]
    problem = cp.Problem(cp.Minimize(cp.sum(f[normals])), [G @ f == -w, *_blocks(grasp, f, length)])
    status = _solve(problem)
    if status == cp.INFEASIBLE:
        return False
    return True if status == cp.OPTIMAL else None


def relative_residuals(grasp: dg.Grasp, solution, wrench: np.ndarray) -> tuple[float, float]:
    """(equilibrium, cone) residual of a force solution relative to the load (see the module
    docstring), computed here from G, f and the cones, not read from the solution."""
    length = moment_arm(grasp)
    load = max(np.abs(wrench[:3]).max(), np.abs(wrench[3:]).max() / length)
    f = np.concatenate(solution.forces)
    r = grasp.grasp_matrix() @ f + wrench
    top = max(np.abs(r[:3]).max(), np.abs(r[3:]).max() / length)
    cone = 0.0
    mu, gamma = grasp.friction, grasp.torsional_friction
    for contact, part in zip(grasp.contacts, solution.forces):
        cone = max(cone, -part[0])
        if contact.model is not ContactModel.FRICTIONLESS:
            cone = max(cone, math.hypot(part[1], part[2]) - mu * part[0])
        if contact.model is ContactModel.SOFT_FINGER:
            cone = max(cone, (abs(part[3]) - gamma * part[0]) / length)
    if solution.cone == "pyramid":  # the inscribed pyramid: judged against the exact cone
        cone = max(0.0, cone)
    reference = load if load > 0.0 else max(1.0, float(np.abs(f).max()))
    return top / reference, cone / reference


def random_wrench(rng: np.random.Generator, length: float) -> np.ndarray:
    magnitude = 10.0 ** rng.uniform(-3, 3)
    force = _unit(rng.normal(size=3)) * magnitude * rng.choice([1.0, 1.0, 0.0])
    torque = _unit(rng.normal(size=3)) * magnitude * length * rng.choice([1.0, 0.0, 0.3])
    return np.concatenate([force, torque])


def _call(name, function, *args, **kwargs):
    """(outcome, value): run one public call and classify its failure mode."""
    try:
        value = function(*args, **kwargs)
    except TYPED as exc:
        return "typed", exc
    except Exception as exc:
        return f"untyped:{type(exc).__name__}:{name}", exc
    return "ok", value


def _finite(value) -> bool:
    if isinstance(value, dg.ForceSolution):
        return bool(np.all(np.isfinite(value.x))) and math.isfinite(value.objective_value)
    return bool(np.all(np.isfinite(np.asarray(value, dtype=float))))


def check_grasp(grasp: dg.Grasp, rng: np.random.Generator, optimizers: dict) -> list[str]:
    """Run the public calls on ``grasp`` and check the invariants; one outcome per call."""
    out: list[str] = []
    verdicts = {}
    for factor in (1.0, 1e6, 1e-6):
        g = grasp if factor == 1.0 else scaled(grasp, factor)
        kind, value = _call("is_force_closure", dg.is_force_closure, g)
        out.append(kind)
        if kind == "typed" and type(value).__name__ == "UndecidableGraspError":
            out.append("note:force_closure_undecidable")
        verdicts[factor] = bool(value) if kind == "ok" else None
    kind, epsilon = _call("epsilon_metric", dg.epsilon_metric, grasp)
    out.append(kind)
    kind_big, epsilon_big = _call("epsilon_metric", dg.epsilon_metric, scaled(grasp, 1e6))
    out.append(kind_big)
    if kind == "ok" and not _finite(epsilon):
        out.append("silent:nonfinite:epsilon_metric")
    verdict = verdicts[1.0]
    for factor in (1e6, 1e-6):
        if verdict is not None and verdicts[factor] is not None and verdicts[factor] != verdict:
            out.append("contradiction:scale")
    if kind == "ok" and kind_big == "ok":
        # Qhull's facet offsets are accurate to about 1e-9 of the primitive wrenches (the
        # resolution epsilon_metric itself uses for "on the boundary"): relative 1e-6 above it.
        resolution = 1e-9 * float(np.abs(quality.primitive_wrenches(grasp)).max())
        if abs(epsilon - epsilon_big) > 1e-6 * abs(epsilon) + resolution:
            out.append("contradiction:epsilon_scale")
    if kind == "ok" and epsilon > EPSILON_TOLERANCE and verdict is False:
        out.append("contradiction:epsilon>tol_not_force_closure")
    if verdict is not None:
        margin = cvxpy_margin(grasp)
        length = moment_arm(grasp)
        if margin is not None:
            if verdict and margin < -1e-6:
                out.append("contradiction:force_closure_but_cvxpy_margin<0")
            if not verdict and margin > 1e-5 and effective_conditioning(grasp, length) > 1e-6:
                out.append("contradiction:not_force_closure_but_cvxpy_margin>0")
    length = moment_arm(grasp)
    wrench = random_wrench(rng, length)
    # The force program, one-shot and through a re-used optimizer, exact and linearised cone.
    for cone in ("lorentz", "pyramid"):
        objective = str(rng.choice(["seed", "l2", "normal_sum"]))
        key = (grasp.models, cone, objective)
        if key not in optimizers:
            optimizers[key] = dg.GraspForceOptimizer(
                grasp.num_contacts, grasp.models, cone=cone, edges=8, objective=objective
            )
        one_shot = (
            "optimize_grasp_forces",
            dg.optimize_grasp_forces,
            (grasp, wrench),
            {"cone": cone, "edges": 8, "objective": objective},
        )
        reused = ("GraspForceOptimizer.solve", optimizers[key].solve, (grasp, wrench), {})
        for name, function, args, kwargs in (one_shot, reused):
            kind, value = _call(name, function, *args, **kwargs)
            out.append(kind)
            if kind == "ok":
                if not _finite(value):
                    out.append(f"silent:nonfinite:{name}")
                    continue
                equality, cone_error = relative_residuals(grasp, value, wrench)
                if equality > RESIDUAL_TOLERANCE:
                    out.append(f"contradiction:relative_equilibrium_residual:{name}")
                if cone_error > RESIDUAL_TOLERANCE:
                    out.append(f"contradiction:relative_cone_residual:{name}")
            if kind == "typed" and isinstance(value, errors.InaccurateSolutionError):
                out.append(f"note:refused_inaccurate:{name}")
            if cone == "lorentz" and verdict:
                if kind == "typed" and isinstance(value, errors.InfeasibleGraspError):
                    out.append(f"contradiction:force_closure_but_infeasible:{name}")
                if kind == "typed" and isinstance(value, errors.InaccurateSolutionError):
                    out.append(f"note:force_closure_refused_inaccurate:{name}")
    if verdict:
        feasible = cvxpy_force_feasible(grasp, wrench)
        if feasible is False:
            out.append("contradiction:force_closure_but_cvxpy_infeasible")
    return out
