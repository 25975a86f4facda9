"""Packaging: the core runs without the optional extras; package files are in place."""

from __future__ import annotations

import subprocess
import sys
import textwrap
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
EXTRAS = ("flax", "optax", "brax", "mujoco", "matplotlib", "tqdm")

_BLOCK_AND_SOLVE = textwrap.dedent(
    """
    import importlib.abc, sys

    BLOCKED = {blocked!r}

    class Block(importlib.abc.MetaPathFinder):
        def find_spec(self, name, path=None, target=None):
            if name.split(".")[0] in BLOCKED:
                raise ImportError(f"{{name}} is an optional extra")
            return None

    sys.meta_path.insert(0, Block())
    import jax, jax.numpy as jnp
    import alpmbd, alpmbd.mpc, alpmbd.schedules, alpmbd.sampler, alpmbd.methods

    target = jnp.linspace(-0.5, 0.5, 8).reshape(4, 2)
    reward = lambda Y: -jnp.sum((Y - target) ** 2, axis=(1, 2))
    method = alpmbd.lp_mbd(sigma_max=1.0, num_samples=64)
    result = alpmbd.Solver(reward, method.config)(jax.random.key(0), jnp.zeros((4, 2)), T=10, schedule=method.schedule)
    start = float(reward(jnp.zeros((1, 4, 2)))[0])
    loaded = sorted(m for m in sys.modules if m.split(".")[0] in BLOCKED)
    print(start, float(result.info.final_reward), loaded)
    """
)


def test_core_runs_without_the_extras():
    code = _BLOCK_AND_SOLVE.format(blocked=EXTRAS)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert out.returncode == 0, out.stderr[-2000:]
    start, final, loaded = out.stdout.split(" ", 2)
    assert loaded.strip() == "[]"
    assert float(final) > 0.2 * float(start)  # start -0.67: the solve removes most of the error


def test_core_dependencies_are_ranges_and_extras_hold_the_rest():
    meta = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    core = meta["dependencies"]
    assert sorted(d.split(">")[0].split("=")[0].split("<")[0] for d in core) == ["jax", "jaxlib", "numpy"]
    assert not any("==" in d for d in core)
    extras = " ".join(" ".join(v) for v in meta["optional-dependencies"].values())
    for name in EXTRAS:
        assert name in extras


def test_constraints_pin_every_declared_package():
    pins = {
        line.split("==")[0].lower()
        for line in (ROOT / "constraints.txt").read_text().splitlines()
        if "==" in line and not line.startswith("#")
    }
    meta = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    declared = list(meta["dependencies"]) + [d for v in meta["optional-dependencies"].values() for d in v]
    names = {d.split(">")[0].split("=")[0].split("<")[0].split("[")[0].lower() for d in declared}
    assert names - {"alpmbd"} <= pins


def test_package_files():
    for name in ("LICENSE", "CITATION.cff", "alpmbd/py.typed"):
        assert (ROOT / name).is_file(), name
    assert "Adaptive Linear Path Model-Based Diffusion" in (ROOT / "CITATION.cff").read_text()


RESULT_TREES = ("results/",)
"""Where committed results live: one tree (summaries, figures, the books that let runs resume)."""


def _tracked_files() -> list[str]:
    if not (ROOT / ".git").exists():
        pytest.skip("not a git checkout (an installed package has no tracked files to count)")
    listed = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True, check=True).stdout
    return listed.split()


def test_results_are_at_most_a_third_of_the_tracked_files_and_live_in_one_tree():
    files = _tracked_files()
    results = [f for f in files if f.startswith(RESULT_TREES)]
    assert len(results) * 3 <= len(files), f"{len(results)} of {len(files)} tracked files are results"
    strays = [f for f in files if f.split("/", 1)[0] in ("evals", "sweeps", "training")]
    assert strays == [], "results live under results/"
    per_record = [f for f in results if "/points/" in f or "/records/cells/" in f]
    assert per_record == [], "a run commits one book of records, not a file per record"


def test_nothing_refers_to_a_path_outside_the_repository():
    outside = ("../" + "shared", "shared/" + "paper", "DESIGN" + ".md", "DESIGN" + " section")
    offenders = []
    for path in ROOT.rglob("*"):
        parts = path.relative_to(ROOT).parts
        if not path.is_file() or parts[0].startswith(".") or parts[0] in ("runs", "build") or "egg-info" in parts[0]:
            continue
        if path.suffix not in (".py", ".md", ".toml", ".cff", ".txt", ".json", ".cfg", "") or "__pycache__" in parts:
            continue
        text = path.read_text(errors="ignore")
        offenders += [f"{path.relative_to(ROOT)}: {s}" for s in outside if s in text]
    assert offenders == []


LAYERS = {
    "validation": 0, "io": 0, "records": 0, "fastmath": 0, "plotting": 0, "provenance": 0, "profiling": 0,
    "schedules": 1, "weighting": 1, "noise": 1,
    "sampler": 2,
    "methods": 3, "devices": 3,
    "tasks": 4,
    "mpc": 5,
    "adaptive": 6,
    "policies": 7,
    "evaluation": 8,
    "experiments": 9,
    "__init__": 3,  # the package root re-exports the core (schedules .. methods)
    "cli": 10, "__main__": 11,
}  # fmt: skip


def _layer(module: str) -> int | None:
    parts = module.split(".")
    return LAYERS.get(parts[1]) if parts[0] == "alpmbd" and len(parts) > 1 else None


def test_no_layer_imports_a_layer_above_it():
    import ast

    upward = []
    for path in (ROOT / "alpmbd").rglob("*.py"):
        module = ".".join(path.relative_to(ROOT).with_suffix("").parts)
        own = _layer(module)
        assert own is not None, f"{module} belongs to no layer"
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                names = [node.module, *(f"{node.module}.{a.name}" for a in node.names)]
            elif isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            else:
                continue
            upward += [f"{module} imports {n}" for n in names if (_layer(n) or -1) > own]
    assert upward == []


def _package_modules() -> dict[str, Path]:
    """``{module: file}`` of every module of the package (a package is its ``__init__.py``)."""
    modules = {}
    for path in (ROOT / "alpmbd").rglob("*.py"):
        parts = path.relative_to(ROOT).with_suffix("").parts
        modules[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    return modules


def _import_graph() -> dict[str, set[str]]:
    """``{module: package modules it imports}``, from every import statement anywhere in it (functions too).

    ``from P import N`` imports module ``P.N`` when there is one, else ``P`` itself; a module ``P.M`` that is
    not found counts as the package above it that is; the implicit import of a module's parent packages
    does not count. Relative imports are resolved.
    """
    import ast

    modules = _package_modules()
    graph: dict[str, set[str]] = {m: set() for m in modules}
    for module, path in modules.items():
        package = module if path.name == "__init__.py" else module.rpartition(".")[0]
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    up = package.split(".")[: len(package.split(".")) - (node.level - 1)]
                    base = ".".join(up + ([node.module] if node.module else []))
                names = [f"{base}.{a.name}" if f"{base}.{a.name}" in modules else base for a in node.names]
            else:
                continue
            for name in names:
                while name not in modules and "." in name:
                    name = name.rpartition(".")[0]
                if name in modules and name != module:
                    graph[module].add(name)
    return graph


def _import_cycles(graph: dict[str, set[str]]) -> list[tuple[str, ...]]:
    """The import cycles of ``graph``: its strongly connected components of two or more modules (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    cycles: list[tuple[str, ...]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while not component or component[-1] != v:
                component.append(stack.pop())
            if len(component) > 1:
                cycles.append(tuple(sorted(component)))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return sorted(cycles)


KNOWN_IMPORT_CYCLES: tuple[tuple[str, ...], ...] = ()
"""Import cycles tolerated for now (each with a comment saying why); none today."""


def test_no_modules_of_the_package_import_each_other():
    """No import cycle, not even through a function-level import (modules that need each other are one concern)."""
    cycles = _import_cycles(_import_graph())
    assert [c for c in cycles if c not in KNOWN_IMPORT_CYCLES] == []


def test_the_import_cycle_check_finds_cycles_through_function_level_imports():
    graph = _import_graph()
    assert "alpmbd.tasks.physics.specs" in graph["alpmbd.tasks.brax_tasks"]  # from alpmbd.tasks.physics.specs import
    assert "alpmbd.tasks.mujoco_rollout" in graph["alpmbd.tasks.brax_tasks"]  # from alpmbd.tasks import mujoco_rollout
    assert "alpmbd.validation" in graph["alpmbd.tasks.brax_tasks"] and "alpmbd" not in graph["alpmbd.tasks.brax_tasks"]
    assert "alpmbd.tasks.mujoco_rollout" in graph["alpmbd.experiments.table1.config"]  # inside __post_init__
    looped = {
        **graph,
        "alpmbd.tasks.mujoco_rollout": graph["alpmbd.tasks.mujoco_rollout"] | {"alpmbd.tasks.brax_tasks"},
    }
    assert _import_cycles(looped) == [("alpmbd.tasks.brax_tasks", "alpmbd.tasks.mujoco_rollout")]
    three = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}
    assert _import_cycles(three) == [("a", "b", "c")]


def test_python_dash_m_and_version():
    import alpmbd

    out = subprocess.run(
        [sys.executable, "-m", "alpmbd", "--version"], capture_output=True, text=True, timeout=120, cwd=ROOT
    )
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.strip() == f"alpmbd {alpmbd.__version__}"
