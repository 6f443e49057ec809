"""FingertipTorqueController: fingertip forces as joint torques, tau = J^T f (docs/allegro.md)."""

from __future__ import annotations

import itertools

import numpy as np
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.framework import BasicVector, LeafSystem


class FingertipTorqueController(LeafSystem):
    """Joint torques of a multi-finger hand that apply given fingertip forces.

    .. pydrake_system::

        name: FingertipTorqueController
        input_ports:
        - state
        - posture
        - fingertip_forces
        output_ports:
        - actuation
        - torque_limit_binding
        - fingertip_positions

    ``state`` is the plant's full state; ``posture`` q_d the hand's joint targets (one per
    joint of :attr:`AllegroHand.joint_names`, in that order); ``fingertip_forces`` f_i (3 per
    contact finger, in W): the force finger i applies to the object at its contact point
    C_i, a point fixed in the finger's distal body B_i (numeric parameter ``contact_points``,
    p_B_iC_i stacked; by default the fingertip sphere centres). For every contact finger, with
    J_i = dp_WC_i/dv restricted to its joints (``CalcJacobianTranslationalVelocity``)::

        F_i   = f_i + P_i K_c (p_WC_i(q_d) - p_WC_i(q)) - D_c J_i v_i    (fingertip impedance)
        tau_i = J_i^T F_i + N_i (K_q (q_d,i - q_i) - D_q v_i),  N_i = I - J_i^T (J_i^T)^+

    (the posture term in the null space of J_i^T, as FRoGGeR's PickupController; p_WC_i(q_d)
    uses the actual palm pose). P_i = I - u_i u_i^T, u_i = f_i / |f_i| (P_i = I when f_i = 0):
    a hybrid force/position law, stiff only across the commanded force, so the force along
    it is the commanded one (a posture a millimetre off the real surface does not change the
    squeeze) while the impedance holds the fingertip against tangential drift. A finger that
    makes no contact is a joint PD on q_d. Each torque is clipped to the hand's limit
    |tau_j| <= tau_max,j (the SDF's effort);
    ``torque_limit_binding`` is 1 for a joint whose unclipped torque exceeded its limit, else
    0. ``actuation`` is in the plant's actuator order of the hand instance (every actuator of
    the instance: those of other joints, e.g. the palm carriage's, get 0);
    ``fingertip_positions`` is p_WC_i(q) stacked (3 per contact finger).
    """

    def __init__(
        self,
        plant,
        hand,
        fingers,
        instance,
        *,
        joint_stiffness: float = 0.5,
        joint_damping: float = 0.02,
        tip_stiffness: float = 300.0,
        tip_damping: float = 3.0,
    ):
        super().__init__()
        self._plant = plant
        self._ctx = plant.CreateDefaultContext()
        self._ctx_d = plant.CreateDefaultContext()
        joints = [plant.GetJointByName(n, instance) for n in hand.joint_names]
        self._q_idx = np.array([j.position_start() for j in joints])
        self._v_idx = np.array([j.velocity_start() for j in joints])
        actuators = [plant.get_joint_actuator(i) for i in plant.GetJointActuatorIndices(instance)]
        by_joint = {a.joint().name(): k for k, a in enumerate(actuators)}
        self._actuator_of = np.array([by_joint[n] for n in hand.joint_names])
        self._num_actuators = len(actuators)
        self._limits = np.asarray(hand.torque_limits, dtype=float)
        names = list(hand.joint_names)
        self._finger_cols = [np.array([names.index(j) for j in f.joints]) for f in fingers]
        #: The contact fingers' joints (hand joint order), and per finger its rows (3) and
        #: its columns in the block-diagonal Jacobian ``_J`` (3 n x their joints).
        self._contact_cols = np.concatenate(self._finger_cols)
        sizes = np.cumsum([0, *(len(cols) for cols in self._finger_cols)])
        self._rows = [slice(3 * i, 3 * i + 3) for i in range(len(fingers))]
        self._blocks = [slice(a, b) for a, b in itertools.pairwise(sizes)]
        self._J = np.zeros((3 * len(fingers), sizes[-1]))
        self._regulariser = 1e-12 * np.eye(3 * len(fingers))
        used = set(np.concatenate(self._finger_cols).tolist())
        self._free_cols = np.array([k for k in range(len(names)) if k not in used], dtype=int)
        self._frames = [plant.GetBodyByName(f.body, instance).body_frame() for f in fingers]
        self._gains = (joint_stiffness, joint_damping, tip_stiffness, tip_damping)
        n, nx = len(fingers), plant.num_multibody_states()
        self.num_fingers = n
        self.DeclareVectorInputPort("state", nx)
        self.DeclareVectorInputPort("posture", len(names))
        self.DeclareVectorInputPort("fingertip_forces", 3 * n)
        default = np.concatenate([np.asarray(f.p_BT, dtype=float) for f in fingers])
        self._points_param = self.DeclareNumericParameter(BasicVector(default))
        self.DeclareVectorOutputPort("actuation", len(actuators), self.CalcActuation)
        self.DeclareVectorOutputPort("torque_limit_binding", len(names), self.CalcBinding)
        self.DeclareVectorOutputPort("fingertip_positions", 3 * n, self.CalcTipPositions)

    def set_contact_points(self, context, points_B) -> None:
        """Set p_B_iC_i (n x 3, each in its finger's distal body frame) in ``context``."""
        vector = np.asarray(points_B, dtype=float).reshape(-1)
        context.get_mutable_numeric_parameter(self._points_param).SetFromVector(vector)

    def contact_points(self, context) -> np.ndarray:
        return context.get_numeric_parameter(self._points_param).get_value().reshape(-1, 3)

    def _kinematics(self, context):
        """(q_hand, v_hand, q_d, points, [(J_i, p_i, p_d_i)]) at the input state."""
        plant, W = self._plant, self._plant.world_frame()
        x = self.get_input_port(0).Eval(context)
        q_d = self.get_input_port(1).Eval(context)
        nq = plant.num_positions()
        plant.SetPositionsAndVelocities(self._ctx, x)
        q_des = x[:nq].copy()
        q_des[self._q_idx] = q_d
        plant.SetPositions(self._ctx_d, q_des)
        points = self.contact_points(context)
        per_finger = []
        for cols, frame, p_B in zip(self._finger_cols, self._frames, points):
            J = plant.CalcJacobianTranslationalVelocity(
                self._ctx, JacobianWrtVariable.kV, frame, p_B, W, W
            )[:, self._v_idx[cols]]
            p = plant.CalcPointsPositions(self._ctx, frame, p_B, W)[:, 0]
            p_d = plant.CalcPointsPositions(self._ctx_d, frame, p_B, W)[:, 0]
            per_finger.append((J, p, p_d))
        v = x[nq:][self._v_idx]
        return x[:nq][self._q_idx], v, q_d, per_finger

    def unclipped_torques(self, context) -> np.ndarray:
        """tau before clipping (hand joint order). Every contact finger at once: the
        fingers' Jacobians as one block-diagonal J (3 n x their joints), so that the null-space
        projection is one solve with the block-diagonal J J^T."""
        kq, dq, kc, dc = self._gains
        q, v, q_d, per_finger = self._kinematics(context)
        f = self.get_input_port(2).Eval(context).reshape(-1, 3)
        tau = np.zeros(len(q))
        posture = kq * (q_d - q) - dq * v
        tau[self._free_cols] = posture[self._free_cols]
        J = self._J
        for rows, block, (J_i, _, _) in zip(self._rows, self._blocks, per_finger):
            J[rows, block] = J_i
        p = np.array([p_i for _, p_i, _ in per_finger])
        p_d = np.array([p_d_i for _, _, p_d_i in per_finger])
        cols = self._contact_cols
        # P_i e_i = e_i - u_i (u_i . e_i), u_i = f_i / |f_i| (u_i = 0, P_i = I, for f_i = 0).
        norm = np.sqrt(np.einsum("ij,ij->i", f, f))[:, None]
        u = np.where(norm > 1e-9, f / np.maximum(norm, 1e-300), 0.0)
        e = kc * (p_d - p)
        F = (f + e - u * np.einsum("ij,ij->i", u, e)[:, None]).reshape(-1) - dc * (J @ v[cols])
        # N b = b - J^T (J J^T)^-1 J b ((J^T)^+ = (J J^T)^-1 J for J of full row rank; a
        # 1e-12 regulariser near singular configurations): one solve, not an SVD.
        b = posture[cols]
        y = np.linalg.solve(J @ J.T + self._regulariser, J @ b)
        tau[cols] = J.T @ (F - y) + b
        return tau

    def CalcActuation(self, context, output):
        tau = np.clip(self.unclipped_torques(context), -self._limits, self._limits)
        u = np.zeros(self._num_actuators)
        u[self._actuator_of] = tau
        output.SetFromVector(u)

    def CalcBinding(self, context, output):
        binding = np.abs(self.unclipped_torques(context)) > self._limits
        output.SetFromVector(binding.astype(float))

    def CalcTipPositions(self, context, output):
        output.SetFromVector(np.concatenate([p for _, p, _ in self._kinematics(context)[3]]))
