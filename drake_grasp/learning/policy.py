"""Policies: a tiny numpy MLP (what the trainer optimises), its ONNX export, and ONNX policies
run with onnxruntime.

A :class:`MLPPolicy` maps an observation (:mod:`drake_grasp.learning.spec`) to an action::

    u = (obs - mid) / half                    (the observation space scaled to [-1, 1])
    h = tanh(u W_k + b_k)  for every hidden layer k
    action = tanh(h W_out + b_out)            (every entry in [-1, 1])

``hidden=()`` is the linear policy ``tanh(u W + b)``. The ONNX graph (:meth:`MLPPolicy.to_onnx`)
is the same computation with the input scaling folded into the first layer (MatMul, Add, Tanh
only): input ``observation`` float32 ``[N, 8]``, output ``action`` float32 ``[N, 4]``. Any
ONNX model with one float input of shape ``[N, 8]`` (or ``[8]``) and one float output of shape
``[N, 4]`` can be used as a policy (:class:`OnnxPolicy`, ``drake-grasp run --policy
PATH.onnx``); its actions are clipped to [-1, 1], and how many entries of a grasp's action were
clipped is that grasp's result column ``policy_clipped``. An output that is not a float tensor,
or that holds a NaN, an infinity or an entry beyond +-:data:`MAX_ACTION` (not an overshoot of
[-1, 1] but a broken policy: an overflow), is refused with GraspInputError naming the policy.
"""

from __future__ import annotations

import json
from importlib import resources
from pathlib import Path

import numpy as np

from drake_grasp._validation import is_file, short
from drake_grasp.errors import GraspInputError
from drake_grasp.learning.spec import (
    ACTION_SIZE,
    OBSERVATION_HIGH,
    OBSERVATION_LOW,
    OBSERVATION_SIZE,
)

INPUT_NAME = "observation"
OUTPUT_NAME = "action"
#: The ONNX opset of the exported graphs (onnxruntime 1.32 runs opsets up to 23).
OPSET = 17

#: Largest |action entry| accepted from a policy (its action space is [-1, 1]; a small
#: overshoot is clipped and counted, beyond this the policy is refused).
MAX_ACTION = 1e3

_MID = 0.5 * (OBSERVATION_HIGH.astype(float) + OBSERVATION_LOW.astype(float))
_HALF = 0.5 * (OBSERVATION_HIGH.astype(float) - OBSERVATION_LOW.astype(float))


class MLPPolicy:
    """A tanh MLP with the layer sizes ``[8, *hidden, 4]``; its parameters as one flat vector
    (:attr:`parameters`, what the cross-entropy method searches)."""

    def __init__(self, hidden: tuple[int, ...] = (), parameters=None):
        self.hidden = tuple(int(h) for h in hidden)
        if any(h < 1 for h in self.hidden):
            raise GraspInputError(f"hidden layer sizes must be >= 1, got {hidden!r}")
        sizes = [OBSERVATION_SIZE, *self.hidden, ACTION_SIZE]
        self.shapes = [(sizes[i], sizes[i + 1]) for i in range(len(sizes) - 1)]
        self.num_parameters = sum(m * n + n for m, n in self.shapes)
        if parameters is None:
            parameters = np.zeros(self.num_parameters)
        self.set_parameters(parameters)

    def set_parameters(self, parameters) -> None:
        theta = np.asarray(parameters, dtype=float).reshape(-1)
        if theta.shape != (self.num_parameters,):
            raise GraspInputError(
                f"a policy with hidden layers {self.hidden} has {self.num_parameters} "
                f"parameters, got {theta.size}"
            )
        self.parameters = theta.copy()
        self.layers, start = [], 0
        for m, n in self.shapes:
            W = theta[start : start + m * n].reshape(m, n)
            b = theta[start + m * n : start + m * n + n]
            self.layers.append((W, b))
            start += m * n + n

    def __call__(self, observation) -> np.ndarray:
        """Actions for one observation (8,) -> (4,) or a batch (N, 8) -> (N, 4), float32."""
        obs = np.asarray(observation, dtype=float)
        single = obs.ndim == 1
        h = (np.atleast_2d(obs) - _MID) / _HALF
        for W, b in self.layers:
            h = np.tanh(h @ W + b)
        action = h.astype(np.float32)
        return action[0] if single else action

    def to_onnx(self, path, metadata: dict | None = None) -> Path:
        """Write the policy as an ONNX graph (MatMul/Add/Tanh, input scaling folded into the
        first layer) to ``path``; ``metadata`` goes into the model's metadata_props."""
        import onnx
        from onnx import TensorProto, helper, numpy_helper

        layers = [(W.copy(), b.copy()) for W, b in self.layers]
        W0, b0 = layers[0]
        # ((x - mid) / half) W0 + b0 = x (W0 / half[:, None]) + (b0 - (mid / half) W0)
        layers[0] = (W0 / _HALF[:, None], b0 - (_MID / _HALF) @ W0)
        nodes, initializers, current = [], [], INPUT_NAME
        for k, (W, b) in enumerate(layers):
            initializers += [
                numpy_helper.from_array(W.astype(np.float32), f"W{k}"),
                numpy_helper.from_array(b.astype(np.float32), f"b{k}"),
            ]
            last = k == len(layers) - 1
            out = OUTPUT_NAME if last else f"h{k}"
            nodes += [
                helper.make_node("MatMul", [current, f"W{k}"], [f"z{k}"]),
                helper.make_node("Add", [f"z{k}", f"b{k}"], [f"a{k}"]),
                helper.make_node("Tanh", [f"a{k}"], [out]),
            ]
            current = out
        graph = helper.make_graph(
            nodes,
            "drake_grasp_policy",
            [helper.make_tensor_value_info(INPUT_NAME, TensorProto.FLOAT, ["N", OBSERVATION_SIZE])],
            [helper.make_tensor_value_info(OUTPUT_NAME, TensorProto.FLOAT, ["N", ACTION_SIZE])],
            initializers,
        )
        model = helper.make_model(
            graph,
            producer_name="drake_grasp",
            opset_imports=[helper.make_opsetid("", OPSET)],
        )
        model.ir_version = 8
        for key, value in (metadata or {}).items():
            entry = model.metadata_props.add()
            entry.key, entry.value = str(key), str(value)
        onnx.checker.check_model(model)
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        onnx.save(model, str(path))
        return path


def _dims(shape) -> list:
    return [d if isinstance(d, int) else "N" for d in shape]


class OnnxPolicy:
    """An ONNX policy run with onnxruntime (CPU): one float input ``[N, 8]`` or ``[8]``, one
    float output ``[N, 4]`` or ``[4]`` (the observation and action of
    :mod:`drake_grasp.learning.spec`). Anything else raises GraspInputError naming the shapes
    found and expected."""

    def __init__(self, path):
        import onnxruntime

        self.path = Path(path)
        if not is_file(self.path):
            raise GraspInputError(f"no such policy file: {short(self.path)!r}")
        options = onnxruntime.SessionOptions()
        options.intra_op_num_threads = 1
        options.inter_op_num_threads = 1
        try:
            self.session = onnxruntime.InferenceSession(
                str(self.path), options, providers=["CPUExecutionProvider"]
            )
        except Exception as exc:  # onnxruntime raises its own exception types
            raise GraspInputError(
                f"cannot load the ONNX policy {str(self.path)!r}: {type(exc).__name__}: {exc}"
            ) from exc
        inputs, outputs = self.session.get_inputs(), self.session.get_outputs()
        expected = (
            f"expected one float input [N, {OBSERVATION_SIZE}] and one float output "
            f"[N, {ACTION_SIZE}]"
        )
        found = (
            "found inputs "
            + ", ".join(f"{i.name} {_dims(i.shape)}" for i in inputs)
            + "; outputs "
            + ", ".join(f"{o.name} {_dims(o.shape)}" for o in outputs)
        )
        if len(inputs) != 1 or len(outputs) != 1:
            raise GraspInputError(f"policy {str(self.path)!r}: {expected}; {found}")
        self._input, self._output = inputs[0], outputs[0]
        in_shape, out_shape = list(self._input.shape), list(self._output.shape)
        ok_in = in_shape[-1:] == [OBSERVATION_SIZE] and len(in_shape) in (1, 2)
        ok_out = out_shape[-1:] == [ACTION_SIZE] and len(out_shape) in (1, 2)
        floats = "float" in self._input.type and "float" in self._output.type
        if not (ok_in and ok_out) or not floats:
            types = f"input {self._input.type}, output {self._output.type}"
            raise GraspInputError(f"policy {str(self.path)!r}: {expected}; {found} ({types})")
        self._batched = len(in_shape) == 2
        self.metadata = dict(self.session.get_modelmeta().custom_metadata_map)

    def __call__(self, observation) -> np.ndarray:
        """Actions (clipped to [-1, 1]) for one observation (8,) or a batch (N, 8)."""
        return np.clip(self.raw_actions(observation), -1.0, 1.0)

    def raw_actions(self, observation) -> np.ndarray:
        """The policy's actions before clipping (checked: :func:`checked_actions`)."""
        obs = np.asarray(observation, dtype=np.float32)
        single = obs.ndim == 1
        batch = np.atleast_2d(obs)
        if self._batched:
            actions = self.session.run([self._output.name], {self._input.name: batch})[0]
        else:
            actions = np.stack(
                [self.session.run([self._output.name], {self._input.name: row})[0] for row in batch]
            )
        actions = checked_actions(actions, f"policy {str(self.path)!r}", len(batch))
        return actions[0] if single else actions


def checked_actions(actions, name: str, rows: int) -> np.ndarray:
    """``actions`` as a float32 (rows, 4) array; GraspInputError naming ``name`` (the policy)
    when they are not floats, not finite, beyond +-:data:`MAX_ACTION` or of another shape."""
    array = np.asarray(actions)
    if not np.issubdtype(array.dtype, np.floating):
        raise GraspInputError(f"{name} returned actions of type {array.dtype}, expected floats")
    if array.size != rows * ACTION_SIZE:
        raise GraspInputError(
            f"{name} returned actions of shape {array.shape}, expected ({rows}, {ACTION_SIZE})"
        )
    array = array.reshape(rows, ACTION_SIZE)
    bad = ~np.isfinite(array) | (np.abs(np.nan_to_num(array, nan=0.0)) > MAX_ACTION)
    if bad.any():
        row, column = (int(i[0]) for i in np.nonzero(bad))
        raise GraspInputError(
            f"{name} returned the action entry {float(array[row, column])!r} (observation "
            f"{row}, entry {column}): actions must be finite and within +-{MAX_ACTION:g} "
            "(they are clipped to [-1, 1])"
        )
    return array.astype(np.float32)


def policy_actions(policy, observations) -> tuple[np.ndarray, np.ndarray]:
    """(actions clipped to [-1, 1], per observation how many entries were clipped) of
    ``policy`` (an :class:`OnnxPolicy` or :class:`MLPPolicy`) for a batch (N, 8)."""
    rows = len(observations)
    if isinstance(policy, OnnxPolicy):
        raw = policy.raw_actions(observations)
    else:
        raw = checked_actions(policy(observations), f"policy {policy!r}", rows)
    raw = np.asarray(raw, dtype=np.float32).reshape(rows, ACTION_SIZE)
    clipped = np.count_nonzero(np.abs(raw) > 1.0, axis=1)
    return np.clip(raw, -1.0, 1.0), clipped


#: The shipped policy (made by ``drake-grasp train``; its command and seed in the sidecar).
SHIPPED_POLICY = "policy.onnx"
SHIPPED_SIDECAR = "policy.json"


def shipped_policy_path() -> Path:
    """The path of the policy shipped in the package (``--policy learned``)."""
    return Path(str(resources.files("drake_grasp.learning") / SHIPPED_POLICY))


def shipped_policy_info() -> dict:
    """The shipped policy's sidecar: the command that made it, seed, steps, date, spec."""
    path = Path(str(resources.files("drake_grasp.learning") / SHIPPED_SIDECAR))
    return json.loads(path.read_text())


def shipped_policy_hand() -> str:
    """The hand the shipped policy was trained with (its sidecar's environment)."""
    from drake_grasp.hands import DEFAULT_HAND

    return shipped_policy_info()["environment"].get("hand", DEFAULT_HAND)


def load_policy(source) -> OnnxPolicy | MLPPolicy:
    """``"learned"`` (the shipped policy), a path to an ``.onnx`` file, or a policy object
    (returned as it is)."""
    if isinstance(source, MLPPolicy | OnnxPolicy):
        return source
    if source == "learned":
        return OnnxPolicy(shipped_policy_path())
    if not isinstance(source, str | Path):
        raise GraspInputError(f"policy must be 'learned' or a path to an .onnx file: {source!r}")
    if Path(source).suffix.lower() != ".onnx":
        raise GraspInputError(f"policy must be 'learned' or a path to an .onnx file: {source!r}")
    return OnnxPolicy(source)
