"""The package's layout rules (STYLE rule 14): shared code names no concrete learner, and code
that works on any learned policy never asks which class a model is."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

import crowdnav_env
import crowdnav_parallel
import seqgail_algo

PACKAGE = Path(seqgail_algo.__file__).parent
#: The concrete learners' packages.
LEARNERS = ("seqgail", "bc", "gail", "fcn", "dagger", "ppo")
#: Their classes (models and policies), as code would name them.
LEARNER_CLASSES = {
    "SeqGAIL",
    "SeqGAILPolicy",
    "SeqGAILMlpPolicy",
    "BC",
    "GAIL",
    "FCN",
    "DAgger",
    "PPO",
    "MaskablePPO",
}


def _modules(folder: Path) -> list[Path]:
    return sorted(folder.rglob("*.py"))


def _is_learner(module: str) -> bool:
    parts = module.split(".")
    return len(parts) >= 2 and parts[0] == "seqgail_algo" and parts[1] in LEARNERS


def _docstrings(tree: ast.AST) -> set[int]:
    """ids of the docstring nodes (texts, not names) of a module and its defs."""
    out = set()
    for node in ast.walk(tree):
        body = getattr(node, "body", None)
        if isinstance(body, list) and body and isinstance(body[0], ast.Expr):
            out.add(id(body[0].value))
    return out


def learner_imports(source: str, module: str) -> list[str]:
    """Where ``source`` (the text of the module ``module``, in ``seqgail_algo``) imports a
    concrete learner: import statements anywhere (in functions and ``TYPE_CHECKING`` blocks
    too, relative ones resolved), and module paths given as strings outside docstrings
    (``importlib.import_module``, lazy-import tables)."""
    tree = ast.parse(source)
    package = module.split(".")[:-1]
    docs = _docstrings(tree)
    found = []
    for node in ast.walk(tree):
        names: list[str] = []
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                up = package[: len(package) - node.level + 1]
                base = ".".join([*up, *([base] if base else [])])
            names = [base, *(f"{base}.{a.name}" for a in node.names)]
        elif (
            isinstance(node, ast.Constant)
            and isinstance(node.value, str)
            and id(node) not in docs
            and node.value.startswith("seqgail_algo.")
        ):
            names = [node.value.split(":")[0]]
        found += [f"{node.lineno}: {n}" for n in names if _is_learner(n)]
    return found


def _module_name(path: Path) -> str:
    return ".".join(path.relative_to(PACKAGE.parent).with_suffix("").parts)


def learner_type_checks(path: Path) -> list[str]:
    """``isinstance`` / ``issubclass`` calls naming a learner class in the module at ``path``."""
    tree = ast.parse(path.read_text(), filename=str(path))
    found = []
    for node in ast.walk(tree):
        if not (
            isinstance(node, ast.Call)
            and isinstance(node.func, ast.Name)
            and node.func.id in ("isinstance", "issubclass")
            and len(node.args) == 2
        ):
            continue
        for name in ast.walk(node.args[1]):
            ident = name.id if isinstance(name, ast.Name) else getattr(name, "attr", None)
            if ident in LEARNER_CLASSES:
                found.append(f"{path.name}:{node.lineno}: isinstance(..., {ident})")
    return found


def test_shared_code_imports_no_learner():
    """``seqgail_algo.common`` imports none of seqgail, bc, gail, fcn, dagger, ppo (not even
    inside a function): the learners come to it through the protocol and registries."""
    found = [
        f"{p.name}:{hit}"
        for p in _modules(PACKAGE / "common")
        for hit in learner_imports(p.read_text(), _module_name(p))
    ]
    assert found == []


def test_the_import_check_sees_every_form():
    source = (
        '"""A docstring naming seqgail_algo.seqgail.policies is no import."""\n'
        "from seqgail_algo.common import shield\n"
        "def f():\n"
        "    from seqgail_algo.seqgail.policies import SeqGAILPolicy\n"
        "    from ..fcn import FCN\n"
        "    import seqgail_algo.bc.bc\n"
        '    return {"seqgail_algo.networks": "seqgail_algo.ppo.ppo"}\n'
    )
    hits = sorted(learner_imports(source, "seqgail_algo.common.probe"))
    assert [h.split(": ")[1] for h in hits] == [
        "seqgail_algo.seqgail.policies",
        "seqgail_algo.seqgail.policies.SeqGAILPolicy",
        "seqgail_algo.fcn",
        "seqgail_algo.fcn.FCN",
        "seqgail_algo.bc.bc",
        "seqgail_algo.ppo.ppo",
    ]


@pytest.mark.parametrize(
    "folder",
    [
        PACKAGE / "common",
        PACKAGE / "benchmark",
        PACKAGE / "cli",
        Path(crowdnav_env.__file__).parent,
        Path(crowdnav_env.__file__).parents[1] / "crowdnav_highway",
        Path(crowdnav_parallel.__file__).parent,
    ],
    ids=lambda p: p.name,
)
def test_code_for_any_policy_asks_no_learner_class(folder):
    """The safety layer, the evaluation, the benchmark and the CLI call the protocol
    (``predict``, ``scored_step``) and never ask whether a model is a SeqGAIL, BC, ..."""
    found = [hit for p in _modules(folder) for hit in learner_type_checks(p)]
    assert found == []
