"""Force closure (thesis 2.3.2, 2.27, 2.28), numpy/scipy only.

Decided with linear programs (``scipy.optimize.linprog``, HiGHS) that bracket the EXACT
(Lorentz) cone margin by cutting planes (:func:`force_closure_margin`), in units free of the
length unit (:func:`_normalised_columns`). A grasp that cannot be decided raises the typed
:class:`~drake_grasp.errors.UndecidableGraspError`, never a guessed boolean. Re-exported by
:mod:`drake_grasp.mechanics.quality`; see ``docs/quality_metrics.md``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.optimize

from drake_grasp._validation import as_positive_float
from drake_grasp.errors import GraspInputError, UndecidableGraspError
from drake_grasp.mechanics.contact import ContactModel
from drake_grasp.mechanics.grasp import Grasp

__all__ = [
    "MIN_CONDITIONING",
    "ForceClosureMargin",
    "characteristic_length",
    "force_closure_margin",
    "is_force_closure",
    "two_finger_force_closure_geometric",
]


def _check_grasp(grasp) -> Grasp:
    if not isinstance(grasp, Grasp):
        raise GraspInputError(f"grasp must be a drake_grasp.Grasp, got {grasp!r}")
    return grasp


def characteristic_length(grasp: Grasp) -> float:
    """rho = max_i ||p_OC_i - p_com|| [m], the largest contact distance from the centre of
    mass (1 m when every contact is at it): the length that makes torques comparable with
    forces, in the force-closure LPs and in the epsilon metric alike."""
    radius = float(np.max(np.linalg.norm(grasp.positions - grasp.center_of_mass, axis=1)))
    return radius if radius > 0.0 else 1.0


@dataclass(frozen=True)
class _EffectiveContact:
    """Which components of one contact can be non-zero, and where they sit in f_eff."""

    normal: int  # index of f_n in f_eff
    tangents: tuple[int, int] | None  # indices of (f_t1, f_t2) if mu > 0 and the model has them
    torsion: int | None  # index of tau_n if a soft finger with gamma > 0


def _effective_columns(
    grasp: Grasp,
) -> tuple[np.ndarray, list[_EffectiveContact], list[int]]:
    """G restricted to the components whose cone has a non-empty interior.

    A point contact with mu = 0 can only push along the normal, and a soft finger with gamma = 0
    has no torsion: those components are identically 0 in the cone, so its interior in R^l is
    empty and (2.28) taken literally would always fail. We drop them, which reduces such a
    contact to the model it really is (frictionless, or point with friction).
    """
    G = grasp.grasp_matrix()
    columns: list[int] = []
    layout: list[_EffectiveContact] = []
    for contact, block in zip(grasp.contacts, grasp.component_slices):
        start = block.start
        normal = len(columns)
        columns.append(start)
        tangents = None
        if contact.model is not ContactModel.FRICTIONLESS and grasp.friction > 0.0:
            tangents = (len(columns), len(columns) + 1)
            columns += [start + 1, start + 2]
        torsion = None
        if contact.model is ContactModel.SOFT_FINGER and grasp.torsional_friction > 0.0:
            torsion = len(columns)
            columns.append(start + 3)
        layout.append(_EffectiveContact(normal, tangents, torsion))
    return G[:, columns], layout, columns


@dataclass(frozen=True)
class ForceClosureMargin:
    """Bounds on the exact force-closure margin t* (see :func:`force_closure_margin`).

    Attributes:
        lower: a margin attained by a verified force (``forces``); -inf if none was found.
        upper: an upper bound from the outer (circumscribed) linearisation; -inf when even the
            relaxation is infeasible (no non-zero internal force exists).
        forces: the certifying internal force, stacked as f_c (2.24) with the normal forces
            summing to 1 (components dropped as degenerate are 0), or ``None``.
        rank: rank of the effective grasp matrix (force closure needs 6).
        iterations: number of linear programs solved.
    """

    lower: float
    upper: float
    forces: np.ndarray | None
    rank: int
    iterations: int


def _exact_margin(f: np.ndarray, layout: list[_EffectiveContact], mu: float, gamma: float) -> float:
    """The largest t with f - t e in every (exact) cone, e the unit-normal-force direction."""
    margin = math.inf
    for contact in layout:
        fn = f[contact.normal]
        margin = min(margin, fn)
        if contact.tangents is not None:
            ft = math.hypot(f[contact.tangents[0]], f[contact.tangents[1]])
            margin = min(margin, fn - ft / mu)
        if contact.torsion is not None:
            margin = min(margin, fn - abs(f[contact.torsion]) / gamma)
    return float(margin)


def _normalised_columns(grasp: Grasp):
    """The effective G (:func:`_effective_columns`) in units free of the length unit.

    With rho the characteristic length (:func:`characteristic_length`, the largest contact
    distance from the centre of mass), the torque rows are divided by rho and the torsion components
    are measured in units of rho (tau' = tau / rho, so their columns are multiplied by rho
    and their bound is |tau'| <= (gamma / rho) f_n). This is an invertible change of rows and
    variables: ker G, the cones and the margin t* are the same sets in other units, but every
    entry of G is at most about 1 whatever the length unit, so that HiGHS' absolute
    tolerances, the rank test and the certified projection mean the same thing at 1e-9 m
    and at 1e3 m. Returns (G, layout, columns, rho, gamma / rho).
    """
    G, layout, columns = _effective_columns(grasp)
    rho = characteristic_length(grasp)
    G = G.copy()
    G[3:] /= rho
    torsion = [c.torsion for c in layout if c.torsion is not None]
    G[:, torsion] *= rho
    return G, layout, columns, rho, grasp.torsional_friction / rho


#: HiGHS' feasibility tolerances (default 1e-7) bound how close the bracket can get (a 1e-7
#: violation of a polygon row costs up to 1e-7 / mu in margin); tightened so that the default
#: gap of 1e-6 is reached also for small mu.
_HIGHS_OPTIONS = {"primal_feasibility_tolerance": 1e-10, "dual_feasibility_tolerance": 1e-10}

#: The linear programs are tried with HiGHS' default choice, then its dual simplex and its
#: interior-point method at their default tolerances, until one reports optimal or
#: infeasible: on nearly degenerate grasps one method can stop with "unknown" or
#: "unbounded" (HiGHS model status 10 or 15) where another still solves it.
_LP_ATTEMPTS = (("highs", _HIGHS_OPTIONS), ("highs-ds", {}), ("highs-ipm", {}))

#: Decisions below this conditioning (sigma_6 / sigma_1 of the normalised effective G) are
#: refused as undecidable: a unit wrench then needs contact forces of at least 1 / sigma_6,
#: beyond what a double-precision force program resolves to 1e-6 of the load.
MIN_CONDITIONING = 1e-9


def _polygon_rows(layout, angles, n: int, mu: float, inner: bool) -> list[np.ndarray]:
    """Linear rows ``row . [f_eff; t] <= 0`` of one polygon per frictional contact.

    Outer (``inner=False``): the tangent lines ``u_j . f_t <= mu (f_n - t)`` at the cut angles
    (a polygon CIRCUMSCRIBED about the cone's section). Inner: the chords between consecutive
    cut points, ``b_j . f_t <= mu cos(d_j / 2) (f_n - t)`` with b_j the bisector and d_j the
    angle between neighbouring cuts (the polygon with its vertices ON the cone: INSCRIBED).
    """
    rows = []
    for contact, theta in zip(layout, angles):
        if contact.tangents is None:
            continue
        if inner:
            gaps = np.diff(np.append(theta, theta[0] + 2.0 * np.pi))
            directions = theta + 0.5 * gaps
            scales = mu * np.cos(0.5 * gaps)
        else:
            directions, scales = theta, np.full(len(theta), mu)
        block = np.zeros((len(directions), n + 1))
        block[:, contact.tangents[0]] = np.cos(directions)
        block[:, contact.tangents[1]] = np.sin(directions)
        block[:, contact.normal] = -scales
        block[:, -1] = scales
        rows.append(block)
    return rows


def _margin_bounds(
    grasp: Grasp,
    decide_at: float | None,
    gap: float,
    max_iterations: int,
    initial_cuts: int = 8,
) -> ForceClosureMargin:
    """Cutting-plane sandwich of t* (see :func:`force_closure_margin`), in the normalised
    units of :func:`_normalised_columns`."""
    G, layout, columns, rho, gamma = _normalised_columns(grasp)
    rank = int(np.linalg.matrix_rank(G))
    n = G.shape[1]
    mu = grasp.friction
    # Variables x = [f_eff (n), t]; minimise -t.
    cost = np.zeros(n + 1)
    cost[-1] = -1.0
    a_eq = np.zeros((7, n + 1))
    a_eq[:6, :n] = G
    for contact in layout:
        a_eq[6, contact.normal] = 1.0
    b_eq = np.zeros(7)
    b_eq[6] = 1.0
    fixed_rows = []
    for contact in layout:
        row = np.zeros(n + 1)  # t - f_n <= 0
        row[contact.normal], row[-1] = -1.0, 1.0
        fixed_rows.append(row)
        if contact.torsion is not None:  # +-tau - gamma (f_n - t) <= 0
            for sign in (1.0, -1.0):
                row = np.zeros(n + 1)
                row[contact.torsion] = sign
                row[contact.normal], row[-1] = -gamma, gamma
                fixed_rows.append(row)
    fixed = np.array(fixed_rows)
    # Cut angles per contact, kept sorted in [0, 2 pi).
    angles = [
        2.0 * np.pi * np.arange(initial_cuts) / initial_cuts if c.tangents is not None else None
        for c in layout
    ]
    null_projector = np.eye(n) - np.linalg.pinv(G) @ G
    lower, upper, best = -math.inf, math.inf, None
    history: list[float] = []
    iterations = 0

    def solve(inner: bool):
        a_ub = np.vstack([fixed, *_polygon_rows(layout, angles, n, mu, inner)])
        for method, options in _LP_ATTEMPTS:
            result = scipy.optimize.linprog(
                cost,
                A_ub=a_ub,
                b_ub=np.zeros(len(a_ub)),
                A_eq=a_eq,
                b_eq=b_eq,
                bounds=[(None, None)] * n + [(None, 1.0)],
                method=method,
                options=options,
            )
            if result.status in (0, 2):  # optimal, or infeasible
                break
        return result

    def certify(x: np.ndarray) -> None:
        # Project onto ker G (removes the LP's ~1e-10 equality residual), renormalise, and
        # measure the exact-cone margin of this force: a verified lower bound.
        nonlocal lower, best
        f = null_projector @ x[:n]
        total = sum(f[c.normal] for c in layout)
        if total > 0.0:
            f = f / total
            candidate = _exact_margin(f, layout, mu, gamma)
            if candidate > lower:
                lower, best = candidate, f

    while iterations < max_iterations:
        outer = solve(inner=False)
        iterations += 1
        if outer.status == 2:  # infeasible: no internal force with sum f_n = 1 at all
            return ForceClosureMargin(-math.inf, -math.inf, None, rank, iterations)
        if outer.status != 0:
            raise UndecidableGraspError(
                f"the force-closure linear programs failed on this grasp ({outer.message}, "
                f"after {len(_LP_ATTEMPTS)} HiGHS methods); margin bracket so far "
                f"[{lower:.3g}, {upper:.3g}]",
                lower,
                upper,
                reason="linear programs failed",
            )
        upper = min(upper, float(-outer.fun))
        certify(outer.x)
        inner = None
        if decide_at is not None and (lower > decide_at or upper <= decide_at):
            break  # decided by the outer LP alone: no inner LP needed
        if upper - lower <= gap:
            break
        if iterations < max_iterations and any(c.tangents is not None for c in layout):
            # The inscribed polygons: their optimum is inside every exact cone, so it
            # certifies a lower bound even where the outer LP's optimum is a degenerate face
            # whose vertices all sit on polygon corners outside the cone.
            inner = solve(inner=True)
            iterations += 1
            if inner.status == 0:
                certify(inner.x)
            else:
                inner = None
        if decide_at is not None and (lower > decide_at or upper <= decide_at):
            break
        history.append(upper - lower)
        if upper - lower <= gap:
            break
        if len(history) > 5 and history[-6] - history[-1] < 1e-3 * gap:  # stalled bracket
            break
        added = False
        for index, contact in enumerate(layout):
            if contact.tangents is None:
                continue
            theta = angles[index]
            new = []
            # Outer: a tangent cut at the direction of a force outside the exact cone.
            x = outer.x
            ft = x[list(contact.tangents)]
            norm = float(np.linalg.norm(ft))
            if norm > mu * (x[contact.normal] - x[-1] + 0.1 * gap) and norm > 0.0:
                new.append(math.atan2(ft[1], ft[0]) % (2.0 * np.pi))
            # Inner: split the chord the inner optimum presses against, where the chord's
            # depth below the cone (in margin units) still exceeds a tenth of the gap.
            if inner is not None:
                x = inner.x
                ft = x[list(contact.tangents)]
                slack = x[contact.normal] - x[-1]
                if np.linalg.norm(ft) > 0.0 and slack > 0.0:
                    phi = math.atan2(ft[1], ft[0]) % (2.0 * np.pi)
                    j = int(np.searchsorted(theta, phi, side="right")) - 1
                    start = theta[j]
                    end = theta[j + 1] if j + 1 < len(theta) else theta[0] + 2.0 * np.pi
                    width = end - start
                    bisector = start + 0.5 * width
                    pressing = math.cos(phi - bisector) * float(np.linalg.norm(ft))
                    bound = mu * math.cos(0.5 * width) * slack
                    depth = slack * (1.0 - math.cos(0.5 * width))
                    if pressing >= bound - 0.1 * gap * mu and depth > 0.1 * gap:
                        new.append(bisector % (2.0 * np.pi))
            for phi in new:
                distance = np.abs((theta - phi + np.pi) % (2.0 * np.pi) - np.pi)
                if distance.min() > 1e-12:
                    theta = np.sort(np.append(theta, phi))
                    added = True
            angles[index] = theta
        if not added:
            break
    if best is not None:  # back to N m and the full stacked layout f_c (2.24)
        for contact in layout:
            if contact.torsion is not None:
                best[contact.torsion] *= rho
        full = np.zeros(grasp.num_components)
        full[columns] = best
        best = full
    return ForceClosureMargin(lower, upper, best, rank, iterations)


def force_closure_margin(
    grasp: Grasp, gap: float = 1e-6, max_iterations: int = 100
) -> ForceClosureMargin:
    """Bracket the exact margin of condition (2.28).

    With e the pure unit normal force at every contact (an interior point of each cone whose
    interior is non-empty, see below), the margin is

        t* = max t  s.t.  G f = 0,  sum_i f_n,i = 1,  f_i - t e_i in FC_i for every contact

    where FC_i is the exact cone (2.1), (2.3) or (2.4): ``f_n - t >= 0``,
    ``||f_t|| <= mu (f_n - t)``, ``|tau_n| <= gamma (f_n - t)``. A force in ker G strictly inside
    the cones exists iff t* > 0 (f - t e in FC with t > 0 puts f in the interior, and an interior
    f keeps f - t e in FC for small t). The normalisation makes t* dimensionless (a fraction of
    the total normal force) and bounded (t* <= 1/n_c).

    The Lorentz constraint is not linear; instead of an SOCP solver (not used in this numpy/scipy
    module) we solve pairs of linear programs with HiGHS: over a CIRCUMSCRIBED polygon (tangent
    lines at the cut angles, 8 to start), whose optimum is an upper bound on t*, and over the
    INSCRIBED polygon of chords between neighbouring cut points, whose optimum lies inside
    every exact cone. Both forces, projected onto ker G and measured against the exact cones,
    give attained lower bounds. Each round adds a tangent cut at every violated f_t of the
    outer optimum (Kelley's cutting planes) and splits every chord the inner optimum presses
    against while the chord is deeper than ``gap / 10``. Iteration stops when
    ``upper - lower <= gap``, after ``max_iterations`` LPs, or when the bracket
    ``upper - lower`` has not shrunk in 6 rounds (the returned bounds are valid either way).
    The inner LP matters on degenerate optima, where the outer LP's vertices all sit on polygon
    corners outside the cone and its force alone never certifies t*. An inscribed
    pyramid alone would only give a conservative answer; this bracket is exact to ``gap``.

    Components whose cone is degenerate (tangents with mu = 0, torsion with gamma = 0) are
    dropped first (they are 0 in every admissible force), see :func:`is_force_closure`. The
    LPs run with the torque rows over the characteristic length and the torsion in units of
    it (:func:`_normalised_columns`): t* and its bracket do not depend on the length unit;
    ``forces`` are returned in N and N m. Raises
    :class:`~drake_grasp.errors.UndecidableGraspError` when every HiGHS method fails on the
    first LP (no bound exists then).
    """
    grasp = _check_grasp(grasp)
    gap = as_positive_float(gap, "gap")
    return _margin_bounds(grasp, None, gap, _check_iterations(max_iterations))


def _check_iterations(max_iterations) -> int:
    if (
        isinstance(max_iterations, bool)
        or not isinstance(max_iterations, int | np.integer)
        or max_iterations < 1
    ):
        raise GraspInputError(f"max_iterations must be an integer >= 1, got {max_iterations!r}")
    return int(max_iterations)


def is_force_closure(grasp: Grasp, tolerance: float = 1e-7, max_iterations: int = 100) -> bool:
    """Force closure per (2.27)-(2.28): rank G = 6 and a force in ker G strictly inside FC.

    "Strictly inside" is decided with a margin: True iff the exact margin t* of
    :func:`force_closure_margin` (a fraction of the total normal force) exceeds ``tolerance``,
    certified by an explicit internal force whose exact-cone margin exceeds it; False when
    rank < 6 (numpy's rank test on the normalised G) or the outer linearisation bounds
    t* <= ``tolerance``. Everything runs in the normalised units of
    :func:`_normalised_columns`, so the verdict does not depend on the length unit.

    Raises :class:`~drake_grasp.errors.UndecidableGraspError` instead of guessing when the
    margin is certified but sigma_6 / sigma_1 of the normalised G is below
    :data:`MIN_CONDITIONING` (a unit wrench would need forces beyond 1e9 x the load, which no
    double-precision force program confirms), when the bracket still straddles ``tolerance``
    after ``max_iterations`` LPs, or when the LPs fail.

    Where the thesis is loose: (2.28) asks for an interior point of FC in R^l, which does not
    exist when mu = 0 (point contacts, soft fingers) or gamma = 0 (soft fingers) although such
    grasps can still be force closure (e.g. 7 frictionless-like contacts). The correct statement
    is for the cone of the components that can be non-zero: a closed convex cone K with non-empty
    interior has G K = R^6 iff rank G = 6 and ker G meets int K. We therefore test rank and the
    margin on G restricted to those components. Consequences: two soft fingers with gamma = 0
    are two point contacts, whose G has rank 5: never force closure; 6 or fewer frictionless
    contacts are never force closure (6 vectors cannot positively span R^6).
    """
    grasp = _check_grasp(grasp)
    tolerance = as_positive_float(tolerance, "tolerance")
    max_iterations = _check_iterations(max_iterations)
    G = _normalised_columns(grasp)[0]
    if G.shape[1] < 7:
        return False
    sigma = np.linalg.svd(G, compute_uv=False)
    if sigma[5] <= sigma[0] * max(G.shape) * np.finfo(float).eps:  # numpy's rank test
        return False
    conditioning = float(sigma[5] / sigma[0])
    bounds = _margin_bounds(grasp, tolerance, 0.01 * tolerance, max_iterations)
    certified = bounds.lower > tolerance
    if bounds.upper <= tolerance and not certified:
        return False
    if certified and conditioning >= MIN_CONDITIONING:
        return True
    if certified:
        reason = (
            f"the normalised grasp matrix is nearly singular (sigma_6 / sigma_1 = "
            f"{conditioning:.3g} < {MIN_CONDITIONING:g}): resisting a unit wrench needs "
            f"forces of {1.0 / sigma[5]:.3g} x the load"
        )
    elif bounds.lower > bounds.upper:
        reason = "the linear programs' bounds on the margin contradict each other"
    else:
        reason = (
            f"the margin is within the bracket's resolution of the tolerance {tolerance:g} "
            f"after {bounds.iterations} linear programs"
        )
    raise UndecidableGraspError(
        f"force closure cannot be decided for this grasp: {reason} (margin bracket "
        f"[{bounds.lower:.6g}, {bounds.upper:.6g}])",
        bounds.lower,
        bounds.upper,
        conditioning,
        reason,
    )


def two_finger_force_closure_geometric(grasp: Grasp) -> bool:
    """The geometric two-soft-finger test (thesis 2.3.2, Zheng & Qian 2005).

    Two soft-finger contacts with mu > 0 and gamma > 0 are in force closure iff the segment
    between them lies strictly inside both friction cones: with d = p_2 - p_1, the squeezing
    force at contact 1 acts along d and at contact 2 along -d, so (normal first, finger pushing
    along -n)

        d . (-n_1) > 0  and  ||d - (d . n_1) n_1|| < mu d . (-n_1)      (contact 1),
        same with -d and n_2                                              (contact 2).

    Point contacts and frictionless contacts (or gamma = 0, or mu = 0) are never force closure
    with two fingers (no moment about the connecting line): False.

    Measured caveat (see ``docs/quality_metrics.md``): with the thesis' DECOUPLED soft-finger
    cone (2.4), ``||f_t|| <= mu f_n`` and ``|tau_n| <= gamma f_n`` independently, this test is
    sufficient but NOT necessary. Equilibrium of two fingers needs ``f_2 = -f_1`` and
    ``d x f_1 = -(tau_1 n_1 + tau_2 n_2)``: when n_1, n_2 and d are not coplanar the torsions
    can balance the moment of a squeezing force that is off the line, and such a force can be
    strictly inside both cones while the line is not (found by :func:`is_force_closure` and
    confirmed with an independent cvxpy SOCP). When n_1, n_2 and d are coplanar (in particular
    n_2 = -n_1, opposite faces of a box) an off-line component is normal to that plane, only
    increases the angle to both normals, and the test is exact.
    """
    grasp = _check_grasp(grasp)
    if grasp.num_contacts != 2:
        raise GraspInputError(
            f"the two-finger test needs exactly 2 contacts, got {grasp.num_contacts}"
        )
    if any(c.model is not ContactModel.SOFT_FINGER for c in grasp.contacts):
        return False
    mu, gamma = grasp.friction, grasp.torsional_friction
    if mu <= 0.0 or gamma <= 0.0:
        return False
    c1, c2 = grasp.contacts
    d = c2.position - c1.position
    if np.linalg.norm(d) == 0.0:
        return False
    for direction, normal in ((d, c1.normal), (-d, c2.normal)):
        push = float(direction @ -normal)
        tangential = float(np.linalg.norm(direction + push * normal))
        if not (push > 0.0 and tangential < mu * push):
            return False
    return True
