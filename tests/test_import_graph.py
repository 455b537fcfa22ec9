"""The package's structure, read from its own imports (module-level, function-level and ``TYPE_CHECKING`` ones
alike): no cycles, arrows that point down the
layers of ARCHITECTURE.md, no app importing another app, the training package never imported by the library."""

from __future__ import annotations

import ast
from collections.abc import Iterator
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "afsmc_gym"

#: Old module paths kept for one minor version: each is an alias of its new module (afsmc_gym._moved).
LEGACY = {
    "afsmc_gym.checks",
    "afsmc_gym.workers",
    "afsmc_gym._moved",
    "afsmc_gym.cliargs",
    "afsmc_gym.robustness.cli",
    "afsmc_gym.robustness.leaderboard.cli",
}
LEGACY_PACKAGES = ("afsmc_gym.evaluation", "afsmc_gym.leaderboard")

#: The layers, bottom up: a module may import modules of its own layer or below. Apps (layer 5) do not import
#: each other; the CLI (layer 6) is the one place that calls them.
LAYERS: dict[str, int] = {
    "core": 0,
    "kernels": 1,
    "controllers": 2,
    "envs": 2,
    "wrappers": 3,
    "sim": 4,
    "paper": 5,
    "robustness": 5,
    "leaderboard": 5,
    "cli": 6,
    "top": 7,
}
APPS = {"paper", "robustness", "leaderboard"}
#: The leaderboard package is the robustness app's second protocol (re-exported there).
SAME_APP = {frozenset({"robustness", "leaderboard"})}


def module_name(path: Path) -> str:
    rel = path.relative_to(ROOT).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def modules(package: Path = PACKAGE) -> dict[str, Path]:
    found = {module_name(p): p for p in sorted(package.rglob("*.py"))}
    return {
        name: p
        for name, p in found.items()
        if name not in LEGACY and not any(name == q or name.startswith(q + ".") for q in LEGACY_PACKAGES)
    }


def _imports(tree: ast.AST, own: str, is_package: bool) -> Iterator[tuple[str, list[str]]]:
    """(module, names) for every import statement, wherever it stands, relative imports resolved."""
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield alias.name, []
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = own.split(".")
                base = base if is_package else base[:-1]
                base = base[: len(base) - (node.level - 1)]
                mod = ".".join([*base, node.module] if node.module else base)
            else:
                mod = node.module or ""
            yield mod, [a.name for a in node.names]


def import_graph(package: Path = PACKAGE) -> dict[str, set[str]]:
    """Module -> the package's modules it imports (``from pkg import sub`` counts as importing ``pkg.sub``)."""
    known = modules(package)
    everything = {module_name(p) for p in package.rglob("*.py")}
    top = package.name
    graph: dict[str, set[str]] = {}
    for name, path in known.items():
        tree = ast.parse(path.read_text(), filename=str(path))
        edges: set[str] = set()
        for mod, names in _imports(tree, name, path.name == "__init__.py"):
            if not (mod == top or mod.startswith(top + ".")):
                continue
            subs = [f"{mod}.{n}" for n in names if f"{mod}.{n}" in everything]
            edges.update(subs if subs and len(subs) == len(names) else [mod, *subs])
        edges.discard(name)
        graph[name] = edges
    return graph


def layer_of(module: str) -> tuple[str, int]:
    parts = module.split(".")
    if module in ("afsmc_gym", "afsmc_gym.__main__") or module.endswith(".__main__"):
        return "top", LAYERS["top"]
    group = parts[1] if len(parts) > 1 and parts[1] in LAYERS else "core"
    return group, LAYERS[group]


def find_cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one module, or a module importing itself (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    out: list[list[str]] = []
    counter = [0]

    def visit(v: str) -> None:
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on_stack.add(v)
        for w in graph.get(v, ()):
            if w not in graph:
                continue
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_the_graph_reader_sees_cycles_and_function_level_imports(tmp_path: Path) -> None:
    """The checker itself: a cycle hidden in a function-level or a TYPE_CHECKING import is a cycle."""
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}
    assert find_cycles(graph) == [["a", "b", "c"]]
    src = (
        "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    import afsmc_gym.x\n"
        "def f():\n    import afsmc_gym.y\n"
    )
    seen = [m for m, _ in _imports(ast.parse(src), "afsmc_gym.z", False)]
    assert "afsmc_gym.y" in seen and "afsmc_gym.x" in seen


def test_no_import_cycles() -> None:
    cycles = find_cycles(import_graph())
    assert cycles == [], f"import cycles: {cycles}"


def test_arrows_point_down_the_layers() -> None:
    upward = []
    for mod, deps in sorted(import_graph().items()):
        group, level = layer_of(mod)
        for dep in sorted(deps):
            dep_group, dep_level = layer_of(dep)
            if dep_level > level:
                upward.append(f"{mod} ({group}) -> {dep} ({dep_group})")
    assert upward == [], "imports that run up a layer:\n" + "\n".join(upward)


#: The training package's layers, bottom up: the residual-RL options under the envs and agents that apply them,
#: the agent spec under the agents, the apps (training, report) above, the design study and the Ray runner on top.
TRAINING = ROOT / "baselines"
TRAINING_LAYERS: dict[str, int] = {
    "baselines.config": 0,
    "baselines.vec_env": 0,
    "baselines.guard": 0,
    "baselines.scoring": 0,
    "baselines.residual": 1,
    "baselines.envs": 2,
    "baselines.spec": 3,
    "baselines.agents": 4,
    "baselines.train": 5,
    "baselines.report": 5,
    "baselines.residual_design": 6,
    "baselines.distributed": 6,
    "baselines": 7,
}


def test_the_training_package_has_no_import_cycles() -> None:
    cycles = find_cycles(import_graph(TRAINING))
    assert cycles == [], f"import cycles in baselines/: {cycles}"


def test_the_training_package_arrows_point_down() -> None:
    graph = import_graph(TRAINING)
    assert set(graph) == set(TRAINING_LAYERS), f"modules without a layer: {sorted(set(graph) ^ set(TRAINING_LAYERS))}"
    upward = [
        f"{mod} -> {dep}"
        for mod, deps in sorted(graph.items())
        for dep in sorted(deps)
        if TRAINING_LAYERS[dep] > TRAINING_LAYERS[mod]
    ]
    assert upward == [], "imports that run up a layer in baselines/:\n" + "\n".join(upward)


def test_no_app_imports_another_app() -> None:
    crossing = []
    for mod, deps in sorted(import_graph().items()):
        group, _ = layer_of(mod)
        for dep in sorted(deps):
            dep_group, _ = layer_of(dep)
            if (
                group in APPS
                and dep_group in APPS
                and group != dep_group
                and frozenset({group, dep_group}) not in SAME_APP
            ):
                crossing.append(f"{mod} -> {dep}")
    assert crossing == [], "apps importing apps:\n" + "\n".join(crossing)


@pytest.mark.parametrize("path", sorted(PACKAGE.rglob("*.py")), ids=lambda p: str(p.relative_to(ROOT)))
def test_the_library_never_imports_the_training_package(path: Path) -> None:
    for mod, _ in _imports(ast.parse(path.read_text()), module_name(path), path.name == "__init__.py"):
        top = mod.split(".")[0]
        assert top not in ("baselines", "afsmc_baselines"), f"{path} imports the training package: {mod}"
