"""Adding a hand is one description plus its model and one registry line (docs/hands.md).

The hand below exists only here: a small two-finger SDF this test writes (a palm and two
prismatic fingers with 2 x 2 pad spheres, 8 cm long, 3 cm travel, 150 N), a description of a
few lines (the parallel jaw's reader on that file), and ``register_hand``. It then runs a
trial and one pipeline grasp like any shipped hand: the trial is bracketed by the two-finger
bound of the 2 kg cube, f* = m g / (2 mu) = 29.73 N.
"""

from __future__ import annotations

import textwrap

import pytest

from drake_grasp import GraspTrial, run_grasp_trial
from drake_grasp.hands import HANDS, ParallelJawHand, load_hand, register_hand

pytestmark = pytest.mark.slow

F_STAR = 2.0 * 9.81 / (2 * 0.33)


def _pad(name: str, y: float, x: float, z: float) -> str:
    return f"""
      <collision name="{name}">
        <pose>{x} {y} {z} 0 0 0</pose>
        <geometry><sphere><radius>0.002</radius></sphere></geometry>
        <drake:proximity_properties>
          <drake:point_contact_stiffness>200000</drake:point_contact_stiffness>
          <drake:hunt_crossley_dissipation>20</drake:hunt_crossley_dissipation>
          <drake:mu_dynamic>0.5</drake:mu_dynamic>
        </drake:proximity_properties>
      </collision>"""


def _finger(side: str, sign: int) -> str:
    pads = "".join(
        _pad(f"pad_{k}", -sign * 0.002, x, z)
        for k, (x, z) in enumerate(
            [(-0.008, -0.008), (-0.008, 0.008), (0.008, -0.008), (0.008, 0.008)]
        )
    )
    return f"""
    <link name="{side}_finger">
      <pose relative_to="palm">0 0 -0.08 0 0 0</pose>
      <inertial>
        <mass>0.04</mass>
        <inertia><ixx>1e-5</ixx><iyy>1e-5</iyy><izz>1e-5</izz><ixy>0</ixy><ixz>0</ixz><iyz>0</iyz></inertia>
      </inertial>{pads}
    </link>
    <joint name="{side}_finger_joint" type="prismatic">
      <parent>palm</parent>
      <child>{side}_finger</child>
      <axis>
        <xyz expressed_in="palm">0 {sign} 0</xyz>
        <limit><lower>0</lower><upper>0.03</upper><effort>150</effort></limit>
        <dynamics><damping>50</damping></dynamics>
      </axis>
    </joint>"""


def write_mini_jaw(path) -> str:
    """The test hand's SDF at ``path``; returns its file:// URL."""
    sdf = f"""<?xml version="1.0"?>
    <sdf version="1.9">
      <model name="mini_jaw">
        <link name="palm">
          <inertial>
            <mass>0.3</mass>
            <inertia><ixx>1e-4</ixx><iyy>1e-4</iyy><izz>1e-4</izz><ixy>0</ixy><ixz>0</ixz><iyz>0</iyz></inertia>
          </inertial>
        </link>{_finger("left", 1)}{_finger("right", -1)}
        <drake:collision_filter_group name="self">
          <drake:member>palm</drake:member>
          <drake:member>left_finger</drake:member>
          <drake:member>right_finger</drake:member>
          <drake:ignored_collision_filter_group>self</drake:ignored_collision_filter_group>
        </drake:collision_filter_group>
      </model>
    </sdf>
    """
    path.write_text(textwrap.dedent(sdf))
    return f"file://{path.resolve()}"


@pytest.fixture()
def mini_jaw(tmp_path):
    url = write_mini_jaw(tmp_path / "mini_jaw.sdf")

    # The whole description: the parallel jaw's reader on this file.
    def describe():
        from drake_grasp.model_io.sdf import read_sdf

        return ParallelJawHand.from_fingers(
            url,
            read_sdf(url),
            ("left_finger_joint", "right_finger_joint"),
            ("left_finger", "right_finger"),
            name="mini_jaw",
            finger_labels=("left", "right"),
            fingertip_radius=0.0,
        )

    register_hand("mini_jaw", describe)  # the registry line
    yield load_hand("mini_jaw")
    HANDS.pop("mini_jaw")


def test_a_hand_defined_in_the_tests_runs_a_trial(mini_jaw):
    assert mini_jaw.max_force == 150.0 and mini_jaw.finger_travel == 0.03
    assert mini_jaw.p_PF == (0.0, 0.0, -0.08)
    short = {"time_step": 2e-3, "lift_duration": 1.0, "hold_duration": 1.0}
    held = run_grasp_trial(GraspTrial(hand="mini_jaw", squeeze_force=1.08 * F_STAR, **short))
    dropped = run_grasp_trial(GraspTrial(hand="mini_jaw", squeeze_force=0.9 * F_STAR, **short))
    assert held.status == "ok" and held.held, held.summary()
    assert dropped.status == "ok" and not dropped.held, dropped.summary()


def test_a_hand_defined_in_the_tests_runs_a_pipeline_grasp(mini_jaw):
    from drake_grasp.pipeline.config import PipelineConfig
    from drake_grasp.pipeline.run import build_jobs
    from drake_grasp.pipeline.stages import process_grasp

    config = PipelineConfig.from_mapping(
        {
            "run": {"hand": "mini_jaw", "grasps": 1, "seed": 3},
            "source": {"policy": "standin"},
            "trial": {"time_step": 3e-3, "lift_duration": 1.0, "hold_duration": 1.0},
        }
    )
    (job,) = build_jobs(config)
    row = process_grasp(job, config)
    assert row["status"] == "ok", row.get("traceback")
    assert row["held_combined"]
    assert row["normal_force_combined_finger0"] == pytest.approx(F_STAR, rel=0.02)
