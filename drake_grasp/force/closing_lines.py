"""The squeeze a radial hand needs: fingers that push along fixed closing lines.

A force-controlled prismatic finger applies its actuator force F along its closing direction
d_i (a unit vector); what the object feels at the contact is that force plus whatever the
finger's joint constraints (the stiff palm) add at right angles to d_i. So the force f_i on
the object at contact i is free except for its component along the closing line,
``d_i . f_i = F``, and it must lie in contact i's friction cone. The smallest common squeeze
that holds the object against the external wrench ``w`` is the second-order cone program

    minimise   F
    subject to d_i . f_i = F                              (each finger's actuator force)
               sum_i f_i = -w_f,  sum_i (p_i - c) x f_i = -w_tau        (equilibrium, G f = -w)
               || f_i - (f_i . m_i) m_i || <= mu (f_i . m_i),  m_i = -n_i   (Coulomb cone)

with point contact with friction (no torsional moment: the radial hand's fingertips are
single spheres). ``f_i . m_i`` is contact i's normal force. Unlike the unconstrained force
optimisation (chapter 4, where each contact force may point anywhere in its cone), the
finger cannot choose the direction of its actuated component: a closing line 15 degrees off
a face normal spends part of the cone on the in-plane tangential force ``F sin 15``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.solvers import ClarabelSolver, MathematicalProgram

from drake_grasp._validation import as_finite_array, as_nonnegative_float
from drake_grasp.errors import GraspInputError, InfeasibleGraspError
from drake_grasp.mechanics.contact import default_tangent


@dataclass(frozen=True)
class ClosingLineSolution:
    """The optimum of :func:`closing_line_squeeze`.

    Attributes:
        squeeze: F, the common actuator force per finger [N].
        forces: (n, 3) contact forces on the object, in O [N].
        normal_forces: (n,) their compressive normal components [N].
    """

    squeeze: float
    forces: np.ndarray
    normal_forces: np.ndarray


def closing_line_squeeze(
    positions, normals, closing_directions, external_wrench, friction, center_of_mass=(0, 0, 0)
) -> ClosingLineSolution:
    """The smallest common squeeze F of fingers pushing along ``closing_directions`` (module
    docstring). All arrays in the object frame O: ``positions`` (n, 3), outward unit
    ``normals`` (n, 3), ``closing_directions`` (n, 3, normalised here), ``external_wrench``
    [force; torque] (6,) at O. Raises InfeasibleGraspError when no squeeze holds."""
    p = as_finite_array(positions, "positions", (None, 3))
    n = as_finite_array(normals, "normals", (len(p), 3))
    d = as_finite_array(closing_directions, "closing_directions", (len(p), 3))
    w = as_finite_array(external_wrench, "external_wrench", (6,))
    c = as_finite_array(center_of_mass, "center_of_mass", (3,))
    mu = as_nonnegative_float(friction, "friction")
    if len(p) == 0:
        raise GraspInputError("closing_line_squeeze needs at least one contact")
    d = d / np.maximum(np.linalg.norm(d, axis=1), 1e-300)[:, None]
    n = n / np.maximum(np.linalg.norm(n, axis=1), 1e-300)[:, None]
    k = len(p)
    prog = MathematicalProgram()
    F = prog.NewContinuousVariables(1, "F")
    f = prog.NewContinuousVariables(3 * k, "f")
    prog.AddLinearCost(np.array([1.0]), 0.0, F)
    force_rows = np.hstack([np.eye(3)] * k)
    torque_rows = np.hstack(
        [np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]]) for r in p - c]
    )
    prog.AddLinearEqualityConstraint(np.vstack([force_rows, torque_rows]), -w, f)
    for i in range(k):
        block = f[3 * i : 3 * i + 3]
        prog.AddLinearEqualityConstraint(np.append(d[i], -1.0)[None, :], [0.0], [*block, F[0]])
        m = -n[i]
        t1 = default_tangent(n[i])
        t2 = np.cross(m, t1)
        prog.AddLorentzConeConstraint(np.vstack([mu * m, t1, t2]), np.zeros(3), block)
    result = ClarabelSolver().Solve(prog)
    if not result.is_success():
        raise InfeasibleGraspError(
            f"no squeeze along the closing lines holds the object ({result.get_solution_result()})"
        )
    forces = np.asarray(result.GetSolution(f), dtype=float).reshape(k, 3)
    return ClosingLineSolution(
        squeeze=float(result.GetSolution(F)[0]),
        forces=forces,
        normal_forces=np.einsum("ij,ij->i", forces, -n),
    )


__all__ = ["ClosingLineSolution", "closing_line_squeeze"]
