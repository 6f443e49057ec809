"""Tests for drake_grasp.learning: the Gymnasium environment, CEM, ONNX policies, the policy
source of the pipeline and the shipped policy."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from drake_grasp.errors import GraspInputError
from drake_grasp.initial.policy import policy_initial_poses
from drake_grasp.initial.standin import sample_initial_poses
from drake_grasp.learning import GraspEnv, MLPPolicy, OnnxPolicy, load_policy, spec
from drake_grasp.learning.cem import CEMConfig, train_cem
from drake_grasp.learning.policy import shipped_policy_info, shipped_policy_path
from drake_grasp.objects.load import load_object

CUBE_BOUND = 2.0 * 9.81 / (2 * 0.33)  # m g / (2 mu) = 29.73 N


def _squeeze_action(force: float, max_force: float = 200.0) -> float:
    return 2.0 * force / max_force - 1.0


# ----------------------------------------------------------------------------- spec


def test_object_features_are_the_hand_derived_extents():
    # Cube: half edge 0.025 m on every axis, 2.0 kg.
    np.testing.assert_allclose(
        spec.object_features(load_object("cube")), [0.025, 0.025, 0.025, 2.0], atol=1e-9
    )
    # Prism standing on its end cap, closed across its vertical faces: apex R = 0.05 along the
    # face, s = R sin45 / (1/2 + cos45) = 0.029289 across, half length 0.05 up; 1.0 kg.
    s = 0.05 * math.sin(math.pi / 4) / (0.5 + math.cos(math.pi / 4))
    np.testing.assert_allclose(
        spec.object_features(load_object("hexagonal_prism")), [0.05, s, 0.05, 1.0], atol=1e-9
    )


def test_action_scaling_to_the_hand_limits():
    pose, squeeze = spec.action_to_pose([1.0, -1.0, 0.5, 0.0], [0.025, 0.025, 0.025, 2.0], 200.0)
    np.testing.assert_allclose(pose, [0.0125, 0.0, -0.0125, math.radians(7.5)], atol=1e-12)
    assert squeeze == pytest.approx(100.0)
    # Out of range actions are clipped, never extrapolated.
    pose, squeeze = spec.action_to_pose([3.0, 0.0, -9.0, 2.0], [0.025, 0.025, 0.025, 2.0], 200.0)
    assert pose[0] == pytest.approx(0.0125) and pose[3] == pytest.approx(-math.radians(15.0))
    assert squeeze == pytest.approx(200.0)


# ----------------------------------------------------------------------------- environment


@pytest.mark.slow
def test_env_passes_the_gymnasium_checker():
    from gymnasium.utils.env_checker import check_env

    env = GraspEnv(objects=("cube",))
    check_env(env, skip_render_check=True)
    assert env.observation_space.shape == (spec.OBSERVATION_SIZE,)
    assert env.action_space.shape == (spec.ACTION_SIZE,)


def test_env_reset_is_seeded_and_observes_only_what_a_policy_sees():
    env = GraspEnv()
    first, info = env.reset(seed=3)
    again, _ = env.reset(seed=3)
    other, _ = env.reset(seed=4)
    np.testing.assert_array_equal(first, again)
    assert not np.array_equal(first, other)
    assert env.observation_space.contains(first)
    features = spec.object_features(load_object(info["object"]))
    # Table pose (x, y, cos, sin), the object's half extents and its (randomised) mass.
    np.testing.assert_allclose(first[4:7], features[:3], rtol=1e-6)
    assert first[7] == pytest.approx(info["mass"], rel=1e-6)
    assert first[2] ** 2 + first[3] ** 2 == pytest.approx(1.0, rel=1e-6)


@pytest.mark.slow
def test_env_reward_held_aligned_grasp_over_a_weak_squeeze():
    env = GraspEnv(objects=("cube",), mass_range=(1.0, 1.0), perception_error=(0.0, 0.0, 0.0))
    env.reset(seed=0)
    # Centred, no yaw, 1.5 x the bound: held, zero moment residual, reward 1 (no penalty).
    _, reward, terminated, truncated, info = env.step(
        np.array([0.0, 0.0, 0.0, _squeeze_action(1.5 * CUBE_BOUND)], dtype=np.float32)
    )
    assert terminated and not truncated
    assert info["held"] and info["moment_residual"] < 1e-12
    assert reward == pytest.approx(1.0, abs=1e-6)
    with pytest.raises(GraspInputError, match="reset"):
        env.step(np.zeros(4, dtype=np.float32))
    # Half the bound: the cube slides out of the pads during the lift.
    env.reset(seed=0)
    _, weak, *_, info = env.step(
        np.array([0.0, 0.0, 0.0, _squeeze_action(0.5 * CUBE_BOUND)], dtype=np.float32)
    )
    assert not info["held"]
    assert weak < 0.1
    # 4 x the bound holds but pays ln(4 / 1.5) x 0.25 for the squeeze.
    env.reset(seed=0)
    _, strong, *_, info = env.step(
        np.array([0.0, 0.0, 0.0, _squeeze_action(4.0 * CUBE_BOUND)], dtype=np.float32)
    )
    assert info["held"]
    assert strong == pytest.approx(1.0 - 0.25 * math.log(4.0 / 1.5), abs=1e-6)


def test_env_rejects_bad_settings():
    with pytest.raises(GraspInputError, match="mass_range"):
        GraspEnv(mass_range=(0.0, 1.0))
    with pytest.raises(GraspInputError, match="unknown object"):
        GraspEnv(objects=("teapot",))
    with pytest.raises(GraspInputError, match="reward"):
        GraspEnv(reward_weights={"speed": 1.0})


# ----------------------------------------------------------------------------- CEM


def test_cem_finds_the_maximum_of_a_known_objective():
    # Reward -|theta - theta*|^2 through the same CEM loop: the mean must approach theta*.
    target = np.linspace(-0.5, 0.5, MLPPolicy().num_parameters)

    def evaluate(candidates, seeds):
        scores = np.array([-np.sum((c - target) ** 2) for c in candidates])
        return np.repeat(scores[:, None], len(seeds), axis=1), np.zeros((len(candidates), 1))

    # weight_scale=1: the target is 0.5 away from the start in every direction, which the
    # default small output-weight exploration (0.03) does not reach in 40 iterations.
    config = CEMConfig(
        steps=40 * 30, population=30, episodes=1, seed=1, eval_episodes=0, weight_scale=1.0
    )
    result = train_cem(config, evaluate=evaluate)
    start = -result.curve[0]["mean_policy_reward"]
    end = float(np.sum((result.policy.parameters - target) ** 2))
    assert end < 0.01 * start
    assert len(result.curve) == 40 and result.episodes == 1200


@pytest.mark.slow
def test_cem_a_few_training_steps_in_the_environment():
    config = CEMConfig(
        steps=4, population=2, episodes=2, workers=1, eval_episodes=1, env={"objects": ("cube",)}
    )
    result = train_cem(config)
    assert result.episodes == 4 and len(result.curve) == 1
    row = result.curve[0]
    assert row["elite_reward"] >= row["population_reward"] >= -1.0
    assert result.evaluation["episodes"] == 1
    assert result.cpu_time_s > 0.0
    # Seeded: the same config gives the same weights.
    again = train_cem(CEMConfig(**{**config.__dict__, "eval_episodes": 0}))
    np.testing.assert_array_equal(again.policy.parameters, result.policy.parameters)


def test_cem_explores_the_output_weights_at_weight_scale_times_the_biases_std():
    # The first population is mean (zeros) + std * N(0, 1): the output layer's weights at
    # initial_std x weight_scale = 0.03, its biases at initial_std = 0.3 (cem.exploration_scale).
    seen = []

    def evaluate(candidates, seeds):
        seen.append(np.array(candidates))
        return np.zeros((len(candidates), len(seeds))), np.zeros((len(candidates), len(seeds)))

    config = CEMConfig(steps=64, population=64, episodes=1, eval_episodes=0)
    assert (config.initial_std, config.weight_scale) == (0.3, 0.1)
    train_cem(config, evaluate=evaluate)
    first = seen[0][1:]  # candidate 0 is the mean itself
    np.testing.assert_array_equal(seen[0][0], 0.0)
    weights, biases = first[:, : 8 * 4], first[:, 8 * 4 :]
    assert abs(weights.std() / 0.03 - 1.0) < 0.1  # 2016 samples: sampling error ~2 %
    assert abs(biases.std() / 0.3 - 1.0) < 0.15  # 252 samples: ~5 %
    # With hidden layers only the output layer is scaled down.
    hidden = MLPPolicy((3,))
    from drake_grasp.learning.cem import exploration_scale

    scale = exploration_scale(hidden, 0.1)
    np.testing.assert_array_equal(scale[: 8 * 3 + 3], 1.0)
    np.testing.assert_array_equal(scale[8 * 3 + 3 : 8 * 3 + 3 + 3 * 4], 0.1)
    np.testing.assert_array_equal(scale[-4:], 1.0)
    with pytest.raises(GraspInputError, match="weight_scale"):
        CEMConfig(weight_scale=0.0)


def test_cem_config_rejects_too_few_steps():
    with pytest.raises(GraspInputError, match="population x episodes"):
        CEMConfig(steps=5, population=4, episodes=2)


# ----------------------------------------------------------------------------- ONNX


@pytest.mark.slow
@pytest.mark.parametrize("hidden", [(), (5,), (6, 3)])
def test_onnx_round_trip_gives_the_numpy_actions(tmp_path, hidden):
    rng = np.random.default_rng(7)
    policy = MLPPolicy(hidden)
    policy.set_parameters(rng.normal(0.0, 1.0, policy.num_parameters))
    path = policy.to_onnx(tmp_path / "p.onnx", metadata={"note": "test"})
    loaded = OnnxPolicy(path)
    observations = rng.uniform(spec.OBSERVATION_LOW, spec.OBSERVATION_HIGH, (50, 8))
    observations = observations.astype(np.float32)
    expected = policy(observations)
    np.testing.assert_allclose(loaded(observations), expected, atol=2e-6)
    np.testing.assert_allclose(loaded(observations[0]), expected[0], atol=2e-6)
    assert loaded.metadata["note"] == "test"
    # Not trivially equal: the actions vary and use the range.
    assert np.ptp(expected, axis=0).min() > 0.1


def _onnx_with_shapes(path, n_in: int, n_out: int):
    import onnx
    from onnx import TensorProto, helper, numpy_helper

    W = numpy_helper.from_array(np.ones((n_in, n_out), dtype=np.float32), "W")
    graph = helper.make_graph(
        [helper.make_node("MatMul", ["obs", "W"], ["act"])],
        "bad",
        [helper.make_tensor_value_info("obs", TensorProto.FLOAT, ["N", n_in])],
        [helper.make_tensor_value_info("act", TensorProto.FLOAT, ["N", n_out])],
        [W],
    )
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)])
    model.ir_version = 8
    onnx.save(model, str(path))
    return path


def test_onnx_policy_with_wrong_shapes_is_refused_naming_them(tmp_path):
    with pytest.raises(GraspInputError, match=r"obs \['N', 7\].*act \['N', 4\]") as info:
        OnnxPolicy(_onnx_with_shapes(tmp_path / "in.onnx", 7, 4))
    assert "[N, 8]" in str(info.value)
    with pytest.raises(GraspInputError, match=r"act \['N', 3\]"):
        OnnxPolicy(_onnx_with_shapes(tmp_path / "out.onnx", 8, 3))
    # The right shapes are accepted, whatever the names.
    assert OnnxPolicy(_onnx_with_shapes(tmp_path / "ok.onnx", 8, 4))(np.zeros(8)).shape == (4,)
    with pytest.raises(GraspInputError, match="no such policy"):
        load_policy(str(tmp_path / "missing.onnx"))
    with pytest.raises(GraspInputError, match="learned"):
        load_policy("policy.pt")
    (tmp_path / "junk.onnx").write_text("not a model")
    with pytest.raises(GraspInputError, match="cannot load"):
        load_policy(str(tmp_path / "junk.onnx"))


def test_cli_run_with_a_wrong_policy_exits_2_in_one_line(tmp_path, capsys):
    from drake_grasp.cli import main

    bad = _onnx_with_shapes(tmp_path / "bad.onnx", 6, 4)
    code = main(["run", "--policy", str(bad), "--no-simulation", "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err.strip()
    assert code == 2
    assert len(err.splitlines()) == 1 and "['N', 6]" in err and "[N, 8]" in err


# ----------------------------------------------------------------------------- shipped policy


def test_shipped_policy_loads_and_records_how_it_was_made():
    info = shipped_policy_info()
    assert info["command"].startswith("drake-grasp train")
    assert f"--seed {info['seed']}" in info["command"]
    assert f"--steps {info['steps']}" in info["command"]
    assert info["observation"]["names"] == list(spec.OBSERVATION_NAMES)
    assert info["action"]["names"] == list(spec.ACTION_NAMES)
    assert info["cpu_time_s"] <= 1200.0  # at most 10 minutes on 2 cores
    policy = load_policy("learned")
    assert isinstance(policy, OnnxPolicy) and policy.path == shipped_policy_path()
    assert json.loads(policy.metadata["drake_grasp"])["seed"] == info["seed"]


def test_policy_poses_are_seeded_and_grow_with_the_batch():
    five = policy_initial_poses("learned", 5, seed=2)
    three = policy_initial_poses("learned", 3, seed=2)
    for a, b in zip(five, three):
        assert a.grasp_id == b.grasp_id
        np.testing.assert_array_equal(a.pose, b.pose)
        assert a.squeeze_force == b.squeeze_force
    other = policy_initial_poses("learned", 3, seed=3)
    assert not np.array_equal(other[0].pose, three[0].pose)
    assert all(p.pose[1] == 0.0 and 0.0 < p.squeeze_force <= 200.0 for p in five)
    with pytest.raises(GraspInputError):
        policy_initial_poses("learned", -1)


def test_shipped_policy_squeezes_above_the_bound_below_the_stand_in():
    # At every mass of the training range (0.5-1.5 x the cube's 2 kg) the shipped policy's
    # mean squeeze is above that mass's bound m g / (2 mu) and below the stand-in's mean. (It
    # hardly follows the mass: 51.7 / 51.9 / 52.0 N, docs/learning.md "The shipped policy".)
    policy = load_policy("learned")
    features = spec.object_features(load_object("cube"))
    rng = np.random.default_rng(0)
    tables = [spec.draw_table_pose(rng) for _ in range(50)]
    standin = np.mean([p.squeeze_force for p in sample_initial_poses(50, seed=0)])
    for scale in (0.5, 1.0, 1.5):
        observed = features.copy()
        observed[3] *= scale
        actions = policy(np.stack([spec.make_observation(observed, t) for t in tables]))
        squeeze = np.mean([spec.action_to_pose(a, observed, 200.0)[1] for a in actions])
        assert scale * CUBE_BOUND < squeeze < standin


# ----------------------------------------------------------------------------- pipeline


@pytest.mark.slow
def test_pipeline_runs_from_the_learned_policy(tmp_path):
    from drake_grasp.pipeline.config import PipelineConfig
    from drake_grasp.pipeline.run import build_jobs, run_pipeline

    config = PipelineConfig.from_mapping(
        {
            "run": {"grasps": 3, "seed": 0, "simulate": False, "out": str(tmp_path), "workers": 1},
            "source": {"policy": "learned"},
        }
    )
    jobs = build_jobs(config)
    poses = policy_initial_poses("learned", 3, seed=0)
    for job, pose in zip(jobs, poses):
        np.testing.assert_allclose(job.pose.pose, pose.pose)  # the cube's G is O
        assert job.pose.squeeze_force == pose.squeeze_force
    frame = run_pipeline(config)
    assert list(frame["status"]) == ["ok"] * 3
    assert (frame["moment_residual_optimized"] < 1e-10).all()
    assert "source.policy = 'learned'" in (tmp_path / "config.txt").read_text()
    with pytest.raises(GraspInputError, match="not both"):
        PipelineConfig.from_mapping({"source": {"policy": "learned", "poses_file": "x.csv"}})


@pytest.mark.slow
def test_cli_run_policy_flag(tmp_path):
    from drake_grasp.cli import build_parser, main

    assert build_parser().parse_args(["run", "--policy", "learned"]).policy == "learned"
    assert build_parser().parse_args(["run", "--policy", "standin"]).policy == "standin"
    out = tmp_path / "out"
    assert main(["run", "--policy", "learned", "--grasps", "2", "--no-simulation",
                 "--workers", "1", "--out", str(out)]) == 0  # fmt: skip
    assert (out / "results.parquet").exists()


def test_the_default_initial_grasps_come_from_the_learned_policy():
    # Issue 13: "the default run should start from a learned guess"; the stand-in on request.
    from drake_grasp.cli import _run_config, build_parser
    from drake_grasp.pipeline.config import PipelineConfig
    from drake_grasp.pipeline.run import build_jobs

    default = PipelineConfig.from_mapping({"run": {"grasps": 3, "seed": 4, "out": None}})
    assert (default.source.policy, default.initial_policy) == ("learned", "learned")
    assert (
        _run_config(build_parser().parse_args(["run"]), PipelineConfig).source.policy == "learned"
    )
    for job, pose in zip(build_jobs(default), policy_initial_poses("learned", 3, seed=4)):
        np.testing.assert_allclose(job.pose.pose, pose.pose)  # the cube's G is O
        assert job.pose.squeeze_force == pose.squeeze_force
    standin = PipelineConfig.from_mapping(
        {"run": {"grasps": 3, "seed": 4, "out": None}, "source": {"policy": "standin"}}
    )
    assert standin.initial_policy is None
    for job, pose in zip(build_jobs(standin), sample_initial_poses(3, seed=4)):
        np.testing.assert_allclose(job.pose.pose, pose.pose)
        assert job.pose.squeeze_force == pose.squeeze_force
    # A file gives the grasps: no policy.
    files = {"run": {"out": None}, "source": {"poses_file": "x.csv"}}
    assert PipelineConfig.from_mapping(files).initial_policy is None


@pytest.mark.slow
def test_cli_train_writes_the_policy_its_sidecar_and_curve(tmp_path, capsys):
    from drake_grasp.cli import main

    out = tmp_path / "p.onnx"
    args = ["train", "--steps", "4", "--seed", "5", "--population", "2", "--episodes", "2",
            "--eval-episodes", "0", "--workers", "1", "--out", str(out)]  # fmt: skip
    assert main(args) == 0
    sidecar = json.loads((tmp_path / "p.json").read_text())
    assert sidecar["command"].startswith(f"drake-grasp train --steps 4 --seed 5 --out {out}")
    assert (sidecar["seed"], sidecar["steps"], sidecar["episodes_trained"]) == (5, 4, 4)
    assert len(sidecar["curve"]) == 1 and (tmp_path / "p_learning_curve.png").stat().st_size > 0
    assert OnnxPolicy(out)(np.zeros(8, dtype=np.float32)).shape == (4,)
    capsys.readouterr()
    assert main(["train", "--steps", "4", "--out", str(tmp_path / "p.txt")]) == 2
    assert ".onnx" in capsys.readouterr().err


@pytest.mark.slow
def test_resume_refuses_another_initial_grasp_source(tmp_path):
    # A run's identity names its policy (path and content digest): resuming a stand-in run
    # with --policy, or a policy run with another ONNX file, is refused, not silently mixed.
    from drake_grasp.pipeline.config import PipelineConfig
    from drake_grasp.pipeline.journal import ResumeMismatchError
    from drake_grasp.pipeline.run import run_pipeline

    def config(policy, resume=False):
        run = {"grasps": 1, "simulate": False, "out": str(tmp_path), "workers": 1}
        return PipelineConfig.from_mapping(
            {"run": {**run, "resume": resume}, "source": {"policy": policy}}
        )

    run_pipeline(config("learned"))
    with pytest.raises(ResumeMismatchError, match=r"policy .*policy\.onnx"):
        run_pipeline(config("standin", resume=True))
    other = MLPPolicy().to_onnx(tmp_path / "zero.onnx")
    with pytest.raises(ResumeMismatchError, match=r"zero\.onnx"):
        run_pipeline(config(str(other), resume=True))
    assert len(run_pipeline(config(resume=True, policy="learned"))) == 1


def test_the_learned_default_is_for_the_hand_it_was_trained_with():
    """The shipped policy was trained with the parallel jaw (its sidecar says so): other hands
    default to the stand-in, and asking them for it is a typed error naming both hands."""
    from drake_grasp.errors import GraspInputError
    from drake_grasp.initial.policy import policy_initial_poses
    from drake_grasp.learning.policy import shipped_policy_hand
    from drake_grasp.pipeline.config import PipelineConfig

    assert shipped_policy_hand() == "parallel_jaw"
    assert PipelineConfig().initial_policy == "learned"
    assert PipelineConfig.from_mapping({"run": {"hand": "three_finger"}}).initial_policy is None
    with pytest.raises(GraspInputError, match="trained for the parallel_jaw, not the three_finger"):
        policy_initial_poses("learned", 1, 0, "cube", "three_finger")
