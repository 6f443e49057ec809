"""GraspState: what the stages of one grasp share (pipeline/stages.py): the job, the config,
the resolved object and hand, each stage's typed result, and the row the stages write from
them."""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from drake_grasp.errors import InfeasibleGraspError
from drake_grasp.force.closing_lines import closing_line_squeeze
from drake_grasp.force.reuse import shared_optimizer
from drake_grasp.hands import load_hand
from drake_grasp.initial.standin import InitialGrasp
from drake_grasp.mechanics.grasp import Grasp
from drake_grasp.pipeline.columns import contacts_columns, quality_columns
from drake_grasp.pipeline.config import GraspJob, PipelineConfig
from drake_grasp.position.centring import unit_residuals


@dataclass
class GraspState:
    """What the stages of one grasp share: inputs, intermediate results and the row."""

    job: GraspJob
    config: PipelineConfig
    replay_dir: str | None
    row: dict
    grasp_object: object = None
    hand: object = None
    #: The opening [m] a file object's rest pose fits (drake_grasp.trials.rest_opening).
    rest_opening: float | None = None
    simulation: object = None
    wrench: np.ndarray | None = None
    initial: InitialGrasp | None = None
    force_only: object = None
    force_only_points: np.ndarray | None = None
    force_only_pad: np.ndarray | None = None
    points: tuple | None = None
    targets: np.ndarray | None = None
    combined: object = None
    #: The optimised grasp's normals (and, for a radial hand, its contacts: the palm pose's).
    optimized_normals: np.ndarray | None = None
    optimized_positions: np.ndarray | None = None
    #: The optimised palm yaw [rad] of a radial hand.
    palm_yaw: float | None = None
    #: The hand's reach limits given to the position controller (:func:`reach_limits`).
    reach: dict = field(default_factory=dict)
    #: X_OH of a 6-DoF job in the hand frame: the reference of the regrasp's approach.
    reference_X_OH: np.ndarray | None = None
    #: How far [rad] the object turned about the vertical while the fingers closed.
    initial_object_turn: float = 0.0
    regrasp_object_turn: float = 0.0
    #: The contacts after the regrasp.
    regrasped: InitialGrasp | None = None
    #: The squeeze the protocol's loads need, the closing-line squeeze of a radial hand and
    #: the per-pad optimum on the regrasp's pad points [N per finger].
    protocol_squeeze: float | None = None
    squeeze_combined: float | None = None
    combined_pad: np.ndarray | None = None
    #: The trial fields of the initial grasp's pose (``Hand.standin_grasp``): the force-only
    #: validation of a hand that plans its fingertip forces runs there.
    initial_grasp_fields: dict | None = None

    def grasp(self, positions, normals) -> Grasp:
        """Contacts of the hand's model (the parallel jaw's soft finger, the three-finger
        gripper's point contact with friction) with the object's friction."""
        obj = self.grasp_object
        return Grasp.from_arrays(
            positions,
            normals,
            obj.friction,
            obj.torsional_friction,
            model=self.hand.contact_model,
            center_of_mass=obj.center_of_mass,
        )

    def cheapest(self, candidates) -> tuple[str, np.ndarray, np.ndarray]:
        """Of ``candidates`` ``[(name, positions, normals), ...]`` the one whose optimal
        normal force (the hand's contact model, the object's weight) is lowest (ties to the
        earlier; the first when none is feasible); each one's optimum goes in the row as
        ``normal_force_target_<name>``."""
        best, best_force = candidates[0], np.inf
        for candidate in candidates:
            name, positions, normals = candidate
            try:
                solution = self.optimizer(len(positions)).solve(
                    self.grasp(positions, normals), self.wrench
                )
            except InfeasibleGraspError:
                continue
            force = float(np.max(solution.normal_forces))
            self.row[f"normal_force_target_{name}"] = force
            if force < best_force * (1.0 - 1e-9):
                best, best_force = candidate, force
        return best

    def record_optimized(self, positions, normals) -> None:
        """The optimised grasp's unit residuals, contacts and quality metrics in the row (its
        normals kept for the regrasp without simulation)."""
        eps_f, eps_tau = unit_residuals(positions, normals)
        self.row["force_residual_optimized"] = eps_f
        self.row["moment_residual_optimized"] = eps_tau
        self.row.update(contacts_columns("optimized", positions, normals))
        self.row.update(quality_columns(self.grasp(positions, normals), "optimized"))
        self.optimized_normals = normals

    def closing_directions_O(self, yaw_W: float) -> np.ndarray:
        """The fingers' closing directions in O (at rest) for a palm yaw ``yaw_W`` in W."""
        return self.hand.closing_directions_W(yaw_W) @ self.grasp_object.rest_rotation

    def closing_line_squeeze(self, positions, normals, yaw_W: float) -> float:
        """The least common squeeze of fingers pushing along their closing lines at palm yaw
        ``yaw_W`` on these contacts
        (:func:`~drake_grasp.force.closing_lines.closing_line_squeeze`)."""
        obj = self.grasp_object
        return closing_line_squeeze(
            positions,
            normals,
            self.closing_directions_O(yaw_W),
            self.wrench,
            obj.friction,
            obj.center_of_mass,
        ).squeeze

    def optimizer(self, num_contacts: int):
        """The force optimiser for ``num_contacts`` contacts of the hand's contact model."""
        config = self.config
        return shared_optimizer(
            num_contacts,
            model=self.hand.contact_model,
            cone=config.force.cone,
            edges=config.force.edges,
            objective=config.force.objective,
        )

    def trial(self, name: str, overrides: dict | None = None, **fields):
        """Run one simulated trial; record its time; raise if its physics failed."""
        simulation = self.simulation
        options = {**self.config.trial_fields(), **(overrides or {}), **fields}
        start = time.perf_counter()
        trial = simulation.GraspTrial(**options)
        # The job's hand, resolved once (stages.process_grasp), unless a trial names another.
        hand = self.hand if trial.hand == self.config.run.hand else load_hand(trial.hand)
        result = simulation.run_grasp_trial(trial, hand, self.rest_opening)
        self.row[f"time_trial_{name}_s"] = time.perf_counter() - start
        if self.hand.plans_fingertip_forces:  # the joints' torque limits bind or not
            self.row[f"torque_limit_binding_{name}"] = bool(result.torque_limit_binding)
            self.row[f"binding_joints_{name}"] = " ".join(result.binding_joints)
        return result

    def replay(self, name: str) -> str | None:
        return None if self.replay_dir is None else str(Path(self.replay_dir) / f"{name}.html")
