"""The Allegro scene: a MultibodyPlant with the table, the object and the Allegro hand on a
free-floating, position-controlled palm, and the Diagram that commands it.

Models: the object (:func:`drake_grasp.load_object`, at its rest pose on the table top z = 0,
as :mod:`drake_grasp.sim.scene` puts it), the table (``package://drake_grasp/table.sdf``), the
palm carriage ``package://drake_grasp/allegro_carriage.sdf`` (instance ``carriage``: palm
x, y, z, yaw, pitch, roll, PD-controlled by its SDF gains) and the Allegro hand (instance
``hand``) with ``hand_root`` welded to the carriage's ``hand_mount`` frame (R_MH = RotY(90 deg),
M the ``palm_mount`` link: at zero palm angles the palm faces down and the fingers point
along +x_W).

Physics choices (docs/allegro.md): SAP at ``time_step``; gravity is off for the carriage and
the hand (they stand for a gravity-compensated arm and a hand whose controller compensates its
own weight, as Allegro's firmware does), on for the object. The object's friction coefficient
is written on the object's and every hand link's collision geometries, so Drake's combination
2 mu1 mu2 / (mu1 + mu2) is exactly the description's mu. Collisions among the hand's own links
(and the carriage) are filtered: the hand's finger links touching each other is not what a
grasp trial measures, and the SDF's boxes overlap at the knuckles.

The Diagram (every system named)::

    palm_trajectory (TrajectorySource, x and v) ──▶ plant carriage desired_state
    posture_trajectory (TrajectorySource, q_d) ──┐
    force_trajectory (TrajectorySource, f_W) ───┤ fingertip_torque_controller ─▶ plant hand
    plant state ────────────────────────────────┘                                actuation
    plant contact_results, state ─▶ finger_contact_sensor (per finger: all four links)

The trial (:mod:`drake_grasp.sim.allegro_trial`) replaces the three trajectories
(``TrajectorySource.UpdateTrajectory``) once it has solved the IK and the forces.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.geometry import CollisionFilterDeclaration, GeometrySet
from pydrake.math import RigidTransform
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlant, MultibodyPlantConfig
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from drake_grasp._validation import as_positive_float
from drake_grasp.hands.allegro import DEFAULT_FINGERS, AllegroHand
from drake_grasp.mechanics.wrenches import GRAVITY
from drake_grasp.model_io.packages import configure_parser
from drake_grasp.sim.contact_sensor import FingerContactSensor
from drake_grasp.sim.fingertip_torque_controller import FingertipTorqueController
from drake_grasp.sim.scene import (
    TABLE_URL,
    object_pose_transform,
    set_contact_friction,
)


@dataclass
class AllegroScene:
    """A built Allegro scene; ``diagram`` is finalized and the rest points into it."""

    grasp_object: object
    hand: AllegroHand
    fingers: tuple  # the AllegroFinger of each contact, contact order
    diagram: Diagram
    plant: MultibodyPlant
    scene_graph: object
    carriage: object
    hand_instance: object
    object_body: object
    controller: FingertipTorqueController
    sensor: FingerContactSensor
    palm_source: TrajectorySource
    posture_source: TrajectorySource
    force_source: TrajectorySource
    hand_q_indices: np.ndarray  # the 16 hand joints' positions in the plant's q, hand order

    def hand_positions(self, plant_context) -> np.ndarray:
        """The hand's 16 joint angles in :attr:`AllegroHand.joint_names` order."""
        return self.plant.GetPositions(plant_context)[self.hand_q_indices]

    def set_hand_positions(self, plant_context, q_hand) -> None:
        q = self.plant.GetPositions(plant_context)
        q[self.hand_q_indices] = q_hand
        self.plant.SetPositions(plant_context, q)

    def apply_parameters(self, root) -> None:
        """Set the object description's mass in ``root`` (inertia scales with it)."""
        plant_context = self.plant.GetMyMutableContextFromRoot(root)
        self.object_body.SetMass(plant_context, self.grasp_object.mass)


def add_allegro_models(plant: MultibodyPlant, scene_graph, grasp_object, hand: AllegroHand):
    """Parse table, object (default pose = rest pose), carriage and hand into ``plant`` (not
    finalized); weld the hand to the carriage, set friction, filter hand self-collisions.
    Returns (carriage, hand_instance, object_body)."""
    parser = configure_parser(Parser(plant))
    parser.AddModels(url=TABLE_URL)
    (object_instance,) = parser.AddModels(url=grasp_object.model_url)
    object_body = plant.GetBodyByName(grasp_object.body_name, object_instance)
    plant.SetDefaultFloatingBaseBodyPose(object_body, object_pose_transform(grasp_object.rest_pose))
    (carriage,) = parser.AddModels(url=hand.carriage_url)
    (hand_instance,) = parser.AddModels(url=hand.model_url)
    plant.WeldFrames(
        plant.GetFrameByName("hand_mount", carriage),
        plant.GetFrameByName("hand_root", hand_instance),
        RigidTransform(),
    )
    hand_bodies = [plant.get_body(i) for i in plant.GetBodyIndices(hand_instance)]
    set_contact_friction(plant, scene_graph, [object_body, *hand_bodies], grasp_object.friction)
    geometries = GeometrySet()
    for body in hand_bodies:
        geometries.Add(plant.GetCollisionGeometriesForBody(body))
    scene_graph.collision_filter_manager().Apply(
        CollisionFilterDeclaration().ExcludeWithin(geometries)
    )
    return carriage, hand_instance, object_body


def build_allegro_scene(
    grasp_object,
    hand: AllegroHand | None = None,
    fingers=DEFAULT_FINGERS,
    *,
    time_step: float = 1e-3,
    gravity: float = GRAVITY,
    controller_options: dict | None = None,
) -> AllegroScene:
    """Build the Allegro Diagram (module docstring) for ``grasp_object`` with contacts made by
    ``fingers`` (names of :data:`drake_grasp.hands.allegro.FINGERS`, in contact order)."""
    hand = hand or AllegroHand.from_model()
    selected = hand.select(fingers)
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlant(
        MultibodyPlantConfig(
            time_step=as_positive_float(time_step, "time_step"),
            discrete_contact_approximation="sap",
        ),
        builder,
    )
    plant.mutable_gravity_field().set_gravity_vector([0.0, 0.0, -gravity])
    carriage, hand_instance, object_body = add_allegro_models(
        plant, scene_graph, grasp_object, hand
    )
    plant.mutable_gravity_field().set_enabled(carriage, False)
    plant.mutable_gravity_field().set_enabled(hand_instance, False)
    plant.Finalize()

    hand_q = np.array(
        [plant.GetJointByName(n, hand_instance).position_start() for n in hand.joint_names]
    )
    controller = builder.AddNamedSystem(
        "fingertip_torque_controller",
        FingertipTorqueController(
            plant, hand, selected, hand_instance, **(controller_options or {})
        ),
    )
    builder.Connect(plant.get_state_output_port(), controller.GetInputPort("state"))
    builder.Connect(
        controller.GetOutputPort("actuation"), plant.get_actuation_input_port(hand_instance)
    )
    n_palm = plant.num_positions(carriage)
    palm_source = builder.AddNamedSystem(
        "palm_trajectory",
        TrajectorySource(
            PiecewisePolynomial(np.zeros((n_palm, 1))),
            output_derivative_order=1,
            zero_derivatives_beyond_limits=True,
        ),
    )
    builder.Connect(palm_source.get_output_port(), plant.get_desired_state_input_port(carriage))
    posture_source = builder.AddNamedSystem(
        "posture_trajectory", TrajectorySource(PiecewisePolynomial(np.zeros((16, 1))))
    )
    builder.Connect(posture_source.get_output_port(), controller.GetInputPort("posture"))
    force_source = builder.AddNamedSystem(
        "force_trajectory", TrajectorySource(PiecewisePolynomial(np.zeros((3 * len(selected), 1))))
    )
    builder.Connect(force_source.get_output_port(), controller.GetInputPort("fingertip_forces"))
    finger_groups = []  # all four links of a finger (joint_k moves link_k)
    for finger in selected:
        finger_groups.append(
            [
                plant.GetBodyByName(f"link_{joint.split('_')[1]}", hand_instance)
                for joint in finger.joints
            ]
        )
    sensor = builder.AddNamedSystem(
        "finger_contact_sensor", FingerContactSensor(plant, object_body, finger_groups)
    )
    builder.Connect(plant.get_contact_results_output_port(), sensor.GetInputPort("contact_results"))
    builder.Connect(plant.get_state_output_port(), sensor.GetInputPort("state"))
    diagram = builder.Build()
    diagram.set_name("allegro_scene")
    return AllegroScene(
        grasp_object=grasp_object,
        hand=hand,
        fingers=selected,
        diagram=diagram,
        plant=plant,
        scene_graph=scene_graph,
        carriage=carriage,
        hand_instance=hand_instance,
        object_body=object_body,
        controller=controller,
        sensor=sensor,
        palm_source=palm_source,
        posture_source=posture_source,
        force_source=force_source,
        hand_q_indices=hand_q,
    )
