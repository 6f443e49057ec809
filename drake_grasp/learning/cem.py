"""Training a grasp policy with the cross-entropy method (CEM) over the weights of a tiny
tanh MLP (:class:`~drake_grasp.learning.policy.MLPPolicy`); ``drake-grasp train``.

Why CEM (docs/learning.md): one episode of :class:`~drake_grasp.learning.env.GraspEnv` is one
grasp attempt (a contextual bandit with a few hundred milliseconds of simulation per sample), the
policy has a few dozen weights and the reward (held or not, residuals of measured contacts) is
not differentiable through the simulation. CEM needs nothing but episode returns, is a few lines
of numpy (no torch, no stable-baselines3), parallelises over episodes, and for a few dozen
parameters converges in a few thousand episodes: minutes on two cores.

One iteration: draw ``population - 1`` weight vectors from N(mean, diag(std^2)) plus the mean
itself; score each on the same ``episodes`` contexts (common random numbers: the candidates are
compared on the same objects, masses, table poses and perception errors; the contexts change
every iteration); refit mean and std to the best ``elite_fraction`` (mean smoothed with
``smoothing``, std plus an extra exploration noise decaying linearly to 0). The curve records
the mean policy's, the population's and the elite's mean reward per iteration.
"""

from __future__ import annotations

import json
import math
import multiprocessing
import platform
import resource
import sys
import time
from dataclasses import asdict, dataclass, field
from datetime import UTC, datetime
from pathlib import Path

import numpy as np

from drake_grasp.errors import GraspInputError
from drake_grasp.hands import DEFAULT_HAND
from drake_grasp.learning import spec
from drake_grasp.learning.policy import MLPPolicy


@dataclass
class CEMConfig:
    """Settings of a CEM run (``steps`` = environment episodes spent on training)."""

    steps: int = 1920
    seed: int = 0
    population: int = 16
    episodes: int = 4
    elite_fraction: float = 0.25
    initial_std: float = 0.3
    weight_scale: float = 0.1
    extra_noise: float = 0.05
    smoothing: float = 0.8
    hidden: tuple[int, ...] = ()
    workers: int = 2
    eval_episodes: int = 20
    env: dict = field(default_factory=dict)

    def __post_init__(self):
        for name in ("steps", "population", "episodes"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise GraspInputError(f"{name} must be an integer >= 1, got {value!r}")
        if self.population < 2:
            raise GraspInputError(f"population must be >= 2, got {self.population}")
        if self.steps < self.population * self.episodes:
            raise GraspInputError(
                f"steps ({self.steps}) must be at least population x episodes "
                f"({self.population} x {self.episodes} = {self.population * self.episodes}): "
                "one CEM iteration"
            )
        if not isinstance(self.seed, int) or self.seed < 0:
            raise GraspInputError(f"seed must be an integer >= 0, got {self.seed!r}")
        if not 0.0 < self.elite_fraction <= 1.0:
            raise GraspInputError(f"elite_fraction must be in (0, 1], got {self.elite_fraction}")
        if not (self.initial_std > 0.0 and self.weight_scale > 0.0 and self.extra_noise >= 0.0):
            raise GraspInputError(
                "initial_std and weight_scale must be > 0 and extra_noise >= 0, got "
                f"{self.initial_std}, {self.weight_scale}, {self.extra_noise}"
            )
        if self.workers < 1 or self.eval_episodes < 0:
            raise GraspInputError("workers must be >= 1 and eval_episodes >= 0")
        self.hidden = tuple(int(h) for h in self.hidden)

    @property
    def iterations(self) -> int:
        return self.steps // (self.population * self.episodes)


@dataclass
class TrainingResult:
    """The trained policy, its learning curve and the run's cost."""

    policy: MLPPolicy
    curve: list[dict]
    evaluation: dict
    cpu_time_s: float
    wall_time_s: float
    episodes: int
    config: CEMConfig


def context_seed(*keys: int) -> int:
    """A reset seed derived from integer keys (run seed, iteration, episode)."""
    return int(np.random.SeedSequence([int(k) for k in keys]).generate_state(1)[0])


def exploration_scale(policy: MLPPolicy, weight_scale: float) -> np.ndarray:
    """Per-parameter factor of the initial std and the extra noise: ``weight_scale`` for the
    weights of the output layer, 1 for everything else (biases, hidden layers).

    Why (docs/learning.md): the observation holds the table pose, which does not change the
    physics; an output-layer weight on it scatters a candidate's action from context to
    context. At std 0.3 on every weight the scatter is about 6 degrees of yaw and 40 N of
    squeeze, against a moment residual that grows tenfold within one degree of the aligned
    grasp; four contexts per candidate cannot rank the weights, so they random-walk, and the
    search settles where tanh saturation hides the scatter (about 12 degrees of yaw). Small
    output weights (the usual small initialisation of a policy's last layer) start every
    candidate close to a context-independent action, which the biases explore."""
    scale = np.ones(policy.num_parameters)
    start = sum(m * n + n for m, n in policy.shapes[:-1])
    m, n = policy.shapes[-1]
    scale[start : start + m * n] = weight_scale
    return scale


_ENV = None


def _episode(args) -> tuple[float, bool, float]:
    """(reward, held, moment residual) of one episode, in a worker (env cached per process)."""
    global _ENV
    theta, hidden, reset_seed, env_kwargs = args
    if _ENV is None or _ENV[0] != env_kwargs:
        from drake_grasp.learning.env import GraspEnv

        _ENV = (env_kwargs, GraspEnv(**env_kwargs))
    env = _ENV[1]
    policy = MLPPolicy(hidden, theta)
    observation, _ = env.reset(seed=reset_seed)
    _, reward, _, _, info = env.step(policy(observation))
    return float(reward), bool(info["held"]), float(info["moment_residual"])


class _Runner:
    """Runs episodes inline (workers = 1) or in a spawn pool; counts them."""

    def __init__(self, workers: int):
        self.pool = None
        if workers > 1:
            self.pool = multiprocessing.get_context("spawn").Pool(workers)

    def map(self, tasks, bar=None):
        results = []
        iterator = map(_episode, tasks) if self.pool is None else self.pool.imap(_episode, tasks)
        for result in iterator:
            results.append(result)
            if bar is not None:
                bar.update(1)
        return results

    def close(self):
        if self.pool is not None:
            self.pool.close()
            self.pool.join()


def train_cem(config: CEMConfig, progress: bool = False, evaluate=None) -> TrainingResult:
    """Train a policy with CEM (module docstring); deterministic for a given config.

    ``evaluate(candidates, seeds) -> (rewards, held)``, both ``(len(candidates), len(seeds))``
    arrays, replaces the GraspEnv episodes (tests use it for a known optimum); by default each
    candidate's weights run one GraspEnv episode per reset seed."""
    start_wall, start_cpu = time.perf_counter(), time.process_time()
    children_before = resource.getrusage(resource.RUSAGE_CHILDREN)
    rng = np.random.default_rng(config.seed)
    template = MLPPolicy(config.hidden)
    size = template.num_parameters
    # Zero weights: the centred, aligned grasp at half the force limit (the benchmark keeps
    # this untrained policy as a control).
    mean = np.zeros(size)
    scale = exploration_scale(template, config.weight_scale)
    std = config.initial_std * scale
    num_elite = max(1, round(config.elite_fraction * config.population))
    curve: list[dict] = []
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=config.iterations * config.population * config.episodes, unit="episode")
    runner = _Runner(config.workers if evaluate is None else 1)
    episodes = 0
    try:
        for iteration in range(config.iterations):
            noise_scale = config.extra_noise * (1.0 - iteration / config.iterations) * scale
            candidates = [mean.copy()] + [
                mean + std * rng.standard_normal(size) for _ in range(config.population - 1)
            ]
            seeds = [context_seed(config.seed, iteration, j) for j in range(config.episodes)]
            if evaluate is None:
                tasks = [(c, config.hidden, s, config.env) for c in candidates for s in seeds]
                results = runner.map(tasks, bar)
                rewards = np.array([r[0] for r in results]).reshape(config.population, -1)
                held = np.array([r[1] for r in results]).reshape(config.population, -1)
            else:
                rewards, held = (np.asarray(v, dtype=float) for v in evaluate(candidates, seeds))
                if bar is not None:
                    bar.update(rewards.size)
            episodes += config.population * config.episodes
            scores = rewards.mean(axis=1)
            elite = np.argsort(-scores, kind="stable")[:num_elite]
            elite_params = np.array([candidates[i] for i in elite])
            mean = config.smoothing * elite_params.mean(axis=0) + (1 - config.smoothing) * mean
            std = elite_params.std(axis=0) + noise_scale
            curve.append(
                {
                    "iteration": iteration,
                    "episodes": episodes,
                    "mean_policy_reward": float(scores[0]),
                    "population_reward": float(scores.mean()),
                    "elite_reward": float(scores[elite].mean()),
                    "population_held": float(held.mean()),
                    "std": float(std.mean()),
                }
            )
            if bar is not None:
                bar.set_postfix(reward=f"{scores[0]:.3f}", elite=f"{scores[elite].mean():.3f}")
        policy = MLPPolicy(config.hidden, mean)
        evaluation = {}
        if config.eval_episodes and evaluate is None:
            tasks = [
                (mean, config.hidden, context_seed(config.seed, 10**6, j), config.env)
                for j in range(config.eval_episodes)
            ]
            results = runner.map(tasks)
            evaluation = {
                "episodes": len(results),
                "reward": float(np.mean([r[0] for r in results])),
                "held_rate": float(np.mean([r[1] for r in results])),
                "moment_residual": float(np.nanmean([r[2] for r in results])),
            }
    finally:
        runner.close()
        if bar is not None:
            bar.close()
    children = resource.getrusage(resource.RUSAGE_CHILDREN)
    children_cpu = (children.ru_utime + children.ru_stime) - (
        children_before.ru_utime + children_before.ru_stime
    )
    return TrainingResult(
        policy=policy,
        curve=curve,
        evaluation=evaluation,
        cpu_time_s=time.process_time() - start_cpu + children_cpu,
        wall_time_s=time.perf_counter() - start_wall,
        episodes=episodes,
        config=config,
    )


def plot_learning_curve(result: TrainingResult, path) -> Path:
    """The learning curve (reward against training episodes) as a PNG (matplotlib, Agg)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    x = [row["episodes"] for row in result.curve]
    fig, ax = plt.subplots(figsize=(6.4, 3.8))
    ax.plot(x, [r["elite_reward"] for r in result.curve], label="elite mean")
    ax.plot(x, [r["population_reward"] for r in result.curve], label="population mean")
    ax.plot(x, [r["mean_policy_reward"] for r in result.curve], "k.-", label="mean policy")
    ax.set_xlabel("training episodes (simulated grasp attempts)")
    ax.set_ylabel(f"mean reward over {result.config.episodes} contexts")
    ax.set_title(
        f"CEM, population {result.config.population}, seed {result.config.seed} "
        f"({result.cpu_time_s:.0f} s CPU)"
    )
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right")
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def spec_record() -> dict:
    """The observation and action spec, for the sidecar."""
    return {
        "observation": {
            "input_name": "observation",
            "shape": ["N", spec.OBSERVATION_SIZE],
            "names": list(spec.OBSERVATION_NAMES),
            "low": spec.OBSERVATION_LOW.tolist(),
            "high": spec.OBSERVATION_HIGH.tolist(),
        },
        "action": {
            "output_name": "action",
            "shape": ["N", spec.ACTION_SIZE],
            "names": list(spec.ACTION_NAMES),
            "range": [-1.0, 1.0],
            "scaling": {
                "dx": f"a0 * {spec.MAX_OFFSET_FRACTION} * extent_x [m]",
                "dz": f"a1 * {spec.MAX_OFFSET_FRACTION} * extent_z [m]",
                "yaw": f"a2 * {math.degrees(spec.MAX_YAW):g} deg",
                "squeeze": "(a3 + 1) / 2 * hand.max_force [N]",
            },
        },
    }


def save_training(result: TrainingResult, out, command: str | None = None) -> dict:
    """Write ``out`` (ONNX), ``<out stem>.json`` (the sidecar) and
    ``<out stem>_learning_curve.png``; return the sidecar."""
    out = Path(out)
    if out.suffix.lower() != ".onnx":
        raise GraspInputError(f"--out must end in .onnx, got {str(out)!r}")
    from drake_grasp.learning.env import REWARD_WEIGHTS, TRIAL_OPTIONS

    config = result.config
    sidecar = {
        "command": command if command is not None else " ".join(["drake-grasp", *sys.argv[1:]]),
        "seed": config.seed,
        "steps": config.steps,
        "episodes_trained": result.episodes,
        "date": datetime.now(UTC).strftime("%Y-%m-%d %H:%M UTC"),
        "cpu_time_s": round(result.cpu_time_s, 1),
        "wall_time_s": round(result.wall_time_s, 1),
        "machine": f"{platform.machine()}, {multiprocessing.cpu_count()} cores",
        "algorithm": "cross-entropy method over the weights of a tanh MLP",
        "cem": {k: v for k, v in asdict(config).items() if k not in ("steps", "seed")},
        "environment": {
            "trial_options": TRIAL_OPTIONS,
            "reward_weights": REWARD_WEIGHTS,
            "perception_error": list(spec.PERCEPTION_ERROR),
            "hand": DEFAULT_HAND,
            **config.env,
        },
        "evaluation": result.evaluation,
        **spec_record(),
        "curve": result.curve,
    }
    result.policy.to_onnx(
        out, metadata={"drake_grasp": json.dumps({k: sidecar[k] for k in ("command", "seed")})}
    )
    out.with_suffix(".json").write_text(json.dumps(sidecar, indent=2) + "\n")
    plot_learning_curve(result, out.with_name(out.stem + "_learning_curve.png"))
    return sidecar
