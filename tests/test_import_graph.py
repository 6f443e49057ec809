"""The package's import graph: no cycle, and the math layers stay free of Drake's systems.

Every import counts, at module level and inside functions alike, and importing
``drake_grasp.hands.x`` runs ``drake_grasp/hands/__init__.py``, so an edge to a submodule is
also an edge to each package above it (GUIDE §1: ``hands/`` imports ``sim/``, never the
reverse; docs/architecture.md). The graph is read from the source with :mod:`ast`, nothing is
imported.
"""

from __future__ import annotations

import ast
import pathlib

import pytest

PACKAGE = pathlib.Path(__file__).resolve().parents[1] / "drake_grasp"
#: The math layers (GUIDE §1): numpy/scipy and pydrake's math, solvers and geometry only.
MATH_LAYERS = ("geometry", "mechanics", "force", "position")
FORBIDDEN_IN_MATH = ("pydrake.systems", "pydrake.multibody")


def _modules() -> dict[str, pathlib.Path]:
    mods = {}
    for f in PACKAGE.rglob("*.py"):
        name = ".".join(f.relative_to(PACKAGE.parent).with_suffix("").parts)
        mods[name.removesuffix(".__init__")] = f
    return mods


def _imported(module: str, path: pathlib.Path) -> set[str]:
    """Every dotted name ``module`` imports (relative imports resolved)."""
    pkg = module if path.name == "__init__.py" else module.rsplit(".", 1)[0]
    out: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parts = pkg.split(".")
                base = ".".join(parts[: len(parts) - node.level + 1] + ([base] if base else []))
            out |= {base} | {f"{base}.{a.name}" for a in node.names}
    return out


def import_graph(mods: dict[str, pathlib.Path]) -> dict[str, set[str]]:
    """module -> the package modules it imports, each package above an imported submodule
    included (its ``__init__`` runs); a module's own enclosing packages are left out (they
    have run before it)."""
    edges = {}
    for m, f in mods.items():
        deps = set()
        for name in _imported(m, f):
            parts = name.split(".")
            for k in range(1, len(parts) + 1):
                deps.add(".".join(parts[:k]))
        edges[m] = {d for d in deps if d in mods and d != m and not m.startswith(d + ".")}
    return edges


def cycles(edges: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan, iterative)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    found: list[list[str]] = []
    for root in sorted(edges):
        if root in index:
            continue
        work = [(root, iter(sorted(edges[root])))]
        index[root] = low[root] = len(index)
        stack.append(root)
        on.add(root)
        while work:
            v, it = work[-1]
            w = next(it, None)
            if w is not None:
                if w not in index:
                    index[w] = low[w] = len(index)
                    stack.append(w)
                    on.add(w)
                    work.append((w, iter(sorted(edges[w]))))
                elif w in on:
                    low[v] = min(low[v], index[w])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[v])
            if low[v] == index[v]:
                comp = []
                while True:
                    w = stack.pop()
                    on.discard(w)
                    comp.append(w)
                    if w == v:
                        break
                if len(comp) > 1:
                    found.append(sorted(comp))
    return found


def test_cycle_finder_finds_a_known_cycle_and_none_in_a_tree():
    # a -> b -> c -> a is one cycle of three; d -> a hangs off it; e alone.
    edges = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}, "e": set()}
    assert cycles(edges) == [["a", "b", "c"]]
    assert cycles({"a": {"b"}, "b": {"c"}, "c": set()}) == []


def test_graph_sees_function_level_imports_and_package_inits():
    mods = _modules()
    edges = import_graph(mods)
    # sim/trial_runner.py is imported by sim/trial.py at module level.
    assert "drake_grasp.sim.trial_runner" in edges["drake_grasp.sim.trial"]
    # hands/radial.py imports sim.prismatic_closing inside a method: the edge is seen, and
    # so is the package drake_grasp.sim whose __init__ that import runs.
    assert "drake_grasp.sim.prismatic_closing" in edges["drake_grasp.hands.radial"]
    assert "drake_grasp.sim" in edges["drake_grasp.hands.radial"]


def test_no_import_cycle():
    found = cycles(import_graph(_modules()))
    assert not found, "import cycles: " + "; ".join(
        f"{len(c)} modules ({', '.join(x.removeprefix('drake_grasp.') for x in c)})" for c in found
    )


@pytest.mark.parametrize("layer", MATH_LAYERS)
def test_math_layers_import_no_drake_systems(layer):
    mods = _modules()
    bad = [
        f"{m} imports {name}"
        for m, f in mods.items()
        if m == f"drake_grasp.{layer}" or m.startswith(f"drake_grasp.{layer}.")
        for name in _imported(m, f)
        if any(name == p or name.startswith(p + ".") for p in FORBIDDEN_IN_MATH)
    ]
    assert not bad, bad
    # Nor through the package: a math layer imports only math layers and the leaf helpers.
    edges = import_graph(mods)
    allowed = {f"drake_grasp.{x}" for x in MATH_LAYERS} | {
        "drake_grasp",
        "drake_grasp.errors",
        "drake_grasp._validation",
        "drake_grasp._lazy",
    }
    upward = [
        f"{m} -> {d}"
        for m in mods
        if m.startswith(f"drake_grasp.{layer}")
        for d in edges[m]
        if not any(d == a or d.startswith(a + ".") for a in allowed)
    ]
    assert not upward, upward


#: The layers of docs/architecture.md, lowest first: a package imports its own layer and
#: the layers below it only.
LAYERS = (
    ("foundations", ("errors", "_validation", "_lazy", "safe_io", "typed_config")),
    ("math", MATH_LAYERS),
    ("descriptions", ("model_io", "objects")),
    ("Drake systems", ("sim",)),
    ("hands", ("hands",)),
    ("trials by hand spec", ("trials",)),
    ("sources", ("initial", "learning")),
    ("jobs", ("pipeline", "field")),
    ("entry", ("cli", "cli_args", "cli_label")),
)


def _layer_of(module: str) -> int | None:
    parts = module.split(".")
    if len(parts) < 2:
        return None  # the root package: its lazy exports name every layer
    for k, (_, packages) in enumerate(LAYERS):
        if parts[1] in packages:
            return k
    raise AssertionError(f"{module} is in no layer of docs/architecture.md")


def test_each_layer_imports_only_the_layers_below_it():
    edges = import_graph(_modules())
    upward = sorted(
        f"{m} -> {d}"
        for m, deps in edges.items()
        for d in deps
        if _layer_of(m) is not None and _layer_of(d) is not None and _layer_of(d) > _layer_of(m)
    )
    assert not upward, upward


#: The names that turn a hand spec into a hand (drake_grasp.hands and drake_grasp.trials).
HAND_LOOKUPS = ("load_hand", "rest_pose_hand", "resolve_hand_spec", "plugin_hands")


def hand_lookups(source: str) -> list[str]:
    """Where ``source`` names a hand lookup (a name or an attribute, however it got there:
    ``load_hand(...)``, ``hands.load_hand``, ``getattr(m, "load_hand")``)."""
    found = []
    for node in ast.walk(ast.parse(source)):
        name = None
        if isinstance(node, ast.Name):
            name = node.id
        elif isinstance(node, ast.Attribute):
            name = node.attr
        elif isinstance(node, ast.Constant) and isinstance(node.value, str):
            name = node.value
        if name in HAND_LOOKUPS:
            found.append(f"line {node.lineno}: {name}")
    return found


def test_the_lookup_finder_sees_each_spelling():
    assert hand_lookups("import x\nx.hands.load_hand('panda')") == ["line 2: load_hand"]
    assert hand_lookups("f = getattr(m, 'rest_pose_hand')") == ["line 1: rest_pose_hand"]
    assert hand_lookups("def f(hand):\n    return hand.closing(1, 2, 3)") == []


def test_sim_receives_its_hand_and_never_looks_one_up():
    # sim/ imports neither hands/ nor the layer above it that resolves specs
    # (drake_grasp.trials), and names no lookup: load_hand runs once per job, above sim/.
    mods = _modules()
    edges = import_graph(mods)
    sim = {
        m: f for m, f in mods.items() if m == "drake_grasp.sim" or m.startswith("drake_grasp.sim.")
    }
    assert len(sim) > 20  # every module of sim/ is read
    above = {"drake_grasp.hands", "drake_grasp.trials"}
    imports = sorted(
        f"{m} -> {d}"
        for m in sim
        for d in edges[m]
        if any(d == a or d.startswith(a + ".") for a in above)
    )
    assert not imports, imports
    lookups = {m: hand_lookups(f.read_text()) for m, f in sim.items()}
    assert not {m: v for m, v in lookups.items() if v}, lookups
