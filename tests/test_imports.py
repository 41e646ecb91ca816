"""The packages' import graph: no circles, the env package (and highway-env's domain)
independent of the learners, and env-only commands that load no learner.

The graph is read from the source with ``ast``: every ``import`` / ``from ... import`` of a
project module counts, at the top of a file, under ``if TYPE_CHECKING:`` or inside a function
(an import inside a function that only dodges a circle is still a circle: STYLE.md rule 15).
Optional heavy dependencies (ray, pygame, highway-env) are not project modules, so their lazy
imports are not edges.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("crowdnav_env", "crowdnav_highway", "crowdnav_parallel", "seqgail_algo")

#: Edges (importer, imported) left out of the graph: none. A lazy import of a project module
#: that closes a circle is a design problem to fix, not to list here.
ALLOWED_EDGES: frozenset[tuple[str, str]] = frozenset()

#: What the env packages (``crowdnav_env``, ``crowdnav_highway``) never import (the learners
#: and their dependencies).
ENV_FORBIDDEN = ("seqgail_algo", "torch", "stable_baselines3", "sb3_contrib")

#: What the parallel backends never import: the env, the learners, and (at import time) ray
#: and torch.
PARALLEL_FORBIDDEN = ("crowdnav_env", "seqgail_algo", "torch", "ray")


@dataclass(frozen=True)
class Edge:
    importer: str
    imported: str
    line: int
    in_function: bool

    def __str__(self) -> str:
        where = "in a function" if self.in_function else "top level"
        return f"{self.importer} -> {self.imported} (line {self.line}, {where})"


def project_modules(root: Path = ROOT) -> dict[str, Path]:
    """Dotted module name -> file, for every module of the packages under ``root``."""
    modules = {}
    for package in PACKAGES:
        for path in sorted((root / package).rglob("*.py")):
            parts = list(path.relative_to(root).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts.pop()
            modules[".".join(parts)] = path
    return modules


def _imported_names(node: ast.Import | ast.ImportFrom, module: str, is_package: bool) -> list[str]:
    """The dotted names an import statement in ``module`` loads (``from a import b``: ``a.b``,
    which :func:`import_edges` takes when it is a module, else ``a``)."""
    if isinstance(node, ast.Import):
        return [alias.name for alias in node.names]
    if node.level:
        base = module.split(".") if is_package else module.split(".")[:-1]
        base = base[: len(base) - (node.level - 1)]
        source = ".".join([*base, *([node.module] if node.module else [])])
    else:
        source = node.module or ""
    return [f"{source}.{alias.name}" for alias in node.names]


def import_edges(root: Path = ROOT) -> list[Edge]:
    """Every import of one project module by another, wherever the statement is."""
    modules = project_modules(root)
    edges = []
    for module, path in modules.items():
        tree = ast.parse(path.read_text(), filename=str(path))
        is_package = path.name == "__init__.py"
        stack: list[tuple[ast.AST, bool]] = [(tree, False)]
        while stack:
            node, in_function = stack.pop()
            for child in ast.iter_child_nodes(node):
                inside = in_function or isinstance(
                    child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)
                )
                if isinstance(child, (ast.Import, ast.ImportFrom)):
                    for name in _imported_names(child, module, is_package):
                        target = _owning_module(name, modules)
                        if target is not None and target != module:
                            edges.append(Edge(module, target, child.lineno, in_function))
                stack.append((child, inside))
    unique = dict.fromkeys(edges)  # one edge per statement, in order
    return [e for e in unique if (e.importer, e.imported) not in ALLOWED_EDGES]


def _owning_module(name: str, modules: dict[str, Path]) -> str | None:
    """The project module ``name`` is, or is in (None: not a project module)."""
    while name and name not in modules:
        name = name.rpartition(".")[0]
    return name or None


def import_cycles(edges: list[Edge]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan), sorted."""
    graph: dict[str, set[str]] = {}
    for e in edges:
        graph.setdefault(e.importer, set()).add(e.imported)
        graph.setdefault(e.imported, set())
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    components: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                components.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return sorted(components)


def describe_cycles(root: Path = ROOT) -> str:
    """Each circle and the imports that make it ("" when there is none)."""
    edges = import_edges(root)
    lines = []
    for component in import_cycles(edges):
        lines.append("circle: " + ", ".join(component))
        members = set(component)
        lines += [
            f"    {e}"
            for e in sorted(edges, key=lambda e: (e.importer, e.line))
            if e.importer in members and e.imported in members
        ]
    return "\n".join(lines)


def test_no_import_circles():
    report = describe_cycles()
    assert report == "", "import circles (move what both sides need to a third module):\n" + (
        report
    )


def test_the_checker_sees_a_circle_hidden_in_a_function(tmp_path):
    """Two modules importing each other, one of them inside a function, are a circle."""
    (tmp_path / "crowdnav_env").mkdir()
    (tmp_path / "seqgail_algo").mkdir()
    (tmp_path / "crowdnav_env" / "__init__.py").write_text("")
    (tmp_path / "seqgail_algo" / "__init__.py").write_text("")
    (tmp_path / "crowdnav_env" / "a.py").write_text("from crowdnav_env.b import g\n")
    (tmp_path / "crowdnav_env" / "b.py").write_text(
        "def g():\n    from . import a  # not at the top: a imports us\n"
    )
    assert import_cycles(import_edges(tmp_path)) == [["crowdnav_env.a", "crowdnav_env.b"]]
    assert "crowdnav_env.b -> crowdnav_env.a (line 2, in a function)" in describe_cycles(tmp_path)


def _forbidden_imports(package: str, forbidden: tuple[str, ...]) -> list[str]:
    """Where the modules of ``package`` import a top-level package of ``forbidden``
    (wherever the statement is)."""
    bad = []
    for module, path in project_modules().items():
        if module.split(".")[0] != package:
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and not node.level:
                names = [node.module or ""]
            else:
                continue
            bad += [
                f"{module}:{node.lineno} imports {n}" for n in names if n.split(".")[0] in forbidden
            ]
    return bad


def test_the_env_packages_import_no_learner():
    for package in ("crowdnav_env", "crowdnav_highway"):
        assert _forbidden_imports(package, ENV_FORBIDDEN) == []


def test_the_parallel_backends_import_neither_the_env_nor_the_learners():
    """crowdnav_parallel imports no crowdnav_env / seqgail_algo module anywhere, ray only
    inside functions (when a Ray backend runs), and loads neither ray nor torch on import."""
    found = _forbidden_imports("crowdnav_parallel", PARALLEL_FORBIDDEN)
    assert [hit for hit in found if not hit.endswith(" imports ray")] == []
    for module, path in project_modules().items():
        if module.split(".")[0] == "crowdnav_parallel":
            top = ast.parse(path.read_text()).body
            names = [a.name for n in top if isinstance(n, ast.Import) for a in n.names]
            names += [n.module or "" for n in top if isinstance(n, ast.ImportFrom)]
            assert not [n for n in names if n.split(".")[0] == "ray"], module
    code = (
        "import sys\n"
        "import crowdnav_parallel\n"
        "from crowdnav_parallel import make_backend\n"
        "make_backend('ray', 2)\n"
        "loaded = [m for m in sys.modules if m.split('.')[0] in "
        f"{PARALLEL_FORBIDDEN!r}]\n"
        "assert not loaded, loaded\n"
    )
    subprocess.run([sys.executable, "-c", code], cwd=ROOT, check=True, timeout=120)


def test_the_crowd_env_needs_nothing_of_highway_env():
    """Only the alias ``crowdnav_env.highway`` (the domain's old path) imports
    ``crowdnav_highway``; the registry names its demonstrators as lazy strings."""
    importers = {
        e.importer
        for e in import_edges()
        if e.importer.startswith("crowdnav_env") and e.imported.startswith("crowdnav_highway")
    }
    assert importers == {"crowdnav_env.highway"}


#: What a command that needs no learner must not load: the learners' packages and their
#: dependencies.
LEARNER_MODULES = (
    "torch",
    "stable_baselines3",
    "sb3_contrib",
    *(f"seqgail_algo.{name}" for name in ("seqgail", "bc", "gail", "fcn", "dagger", "ppo")),
)


def _loaded_after(args: list[str], cwd: Path = ROOT) -> list[str]:
    """Run ``crowdnav ARGS`` in a fresh interpreter (``--help`` exits 0); the
    :data:`LEARNER_MODULES` it loaded (a package counts when any module of it is loaded)."""
    code = (
        "import sys\n"
        "from seqgail_algo.cli import main\n"
        "try:\n"
        f"    code = main({args!r})\n"
        "except SystemExit as e:\n"
        "    code = e.code\n"
        "assert code in (0, None), code\n"
        f"watched = {LEARNER_MODULES!r}\n"
        "print(sorted(w for w in watched if any(m == w or m.startswith(w + '.') "
        "for m in sys.modules)))\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=300,
        check=True,
    )
    return ast.literal_eval(out.stdout.strip().splitlines()[-1])


#: Every command's ``--help`` (``crowdnav train``'s lists the trainers, whose table imports the
#: learners' configs, not torch: checked apart).
HELPS = [
    [],
    ["render"],
    ["quickstart"],
    ["demos"],
    ["demos", "generate"],
    ["demos", "list"],
    ["benchmark"],
    ["evaluate"],
    ["tune"],
    ["upo-benchmark"],
]


@pytest.mark.parametrize("command", HELPS, ids=lambda c: " ".join(["crowdnav", *c, "--help"]))
def test_help_loads_no_learner(command):
    assert _loaded_after([*command, "--help"]) == []


def test_train_help_loads_no_torch():
    loaded = _loaded_after(["train", "--help"])
    assert not {"torch", "stable_baselines3", "sb3_contrib"} & set(loaded), loaded


def test_env_only_commands_load_no_learner(tmp_path):
    """``crowdnav demos list|generate``, ``render`` of a named policy and ``quickstart``, on
    small arguments."""
    assert _loaded_after(["demos", "list"]) == []
    demos = ["demos", "generate", "--scenario", "circle_crossing", "--episodes", "1"]
    demos += ["--policy", "goal-seeking", "--n-humans", "2", "--no-progress"]
    assert _loaded_after([*demos, "--out", str(tmp_path / "demos")]) == []
    assert (tmp_path / "demos" / "crowdnav" / "circle_crossing").is_dir()
    gif = tmp_path / "episode.gif"
    render = ["render", "goal-seeking", "--seed", "3", "--n-humans", "2", "--out", str(gif)]
    assert _loaded_after(render) == []
    assert gif.is_file()
    quick = ["quickstart", "--out", str(tmp_path / "quick"), "--n-humans", "2"]
    quick += ["--episodes", "1", "--expert-episodes", "1", "--steps", "20"]
    assert _loaded_after(quick) == []
    assert (tmp_path / "quick" / "summary.json").is_file()


def test_the_cli_runs_as_a_module():
    """``python -m seqgail_algo.cli`` is the ``crowdnav`` command."""
    out = subprocess.run(
        [sys.executable, "-m", "seqgail_algo.cli", "demos", "list"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
        check=True,
    )
    assert out.stdout.startswith("looked in: ")
