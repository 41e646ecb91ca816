"""The trained models that ship with the package, loaded by name (issue 32).

A name is ``crowdnav/<set>/<learner>``: a benchmark test set (``open``, ``room``, ``dense``,
``corridor``) and a trainer kind (``seqgail``, ``bc-lstm``). Its files are
``seqgail_algo/models/crowdnav/<set>/<learner>.zip``, a slim save (the generator's weights
only), and ``<learner>.json`` beside it (what ``crowdnav train`` writes, so that ``crowdnav
evaluate`` reads it as any saved model). :data:`MANIFEST` holds, for each name, the command
that trained it, its seed and dataset, and its test-set figures with the commands that measured
them; ``scripts/train_shipped_models.py`` writes the files and the manifest.

``SeqGAIL.load("crowdnav/room/seqgail")`` finds the file through :func:`shipped_file` when the
string is not an existing path; ``crowdnav models list`` prints the names and their figures;
``python -m seqgail_algo.models`` prints the table of docs/saving.md. This module imports no
learner (nor torch).
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

#: The folder of the shipped files (package data).
MODELS_DIR = Path(__file__).resolve().parent
#: The manifest: ``{"format": 1, "models": {name: entry}}``.
MANIFEST = MODELS_DIR / "manifest.json"
MANIFEST_FORMAT = 1
#: The first part of every name (the domain).
DOMAIN = "crowdnav"
#: The figures the manifest records (the keys of
#: :func:`~crowdnav_env.evaluation.summarize_comparison`, wall time left out) and their
#: columns in :func:`markdown`: (key, header, decimals).
FIGURES: tuple[tuple[str, str, int], ...] = (
    ("success_rate", "success", 2),
    ("collision_rate", "collision", 2),
    ("timeout_rate", "timeout", 2),
    ("mean_time_to_goal", "time to goal (s)", 1),
    ("mean_path_length", "path length (m)", 1),
    ("mean_min_human_distance", "min dist. people (m)", 2),
    ("mean_discomfort_frequency", "discomfort", 3),
    ("mean_heading_change", "heading change (rad)", 1),
    ("mean_distance_metric", "distance metric (m)", 2),
    ("mean_f1_error", "f1 error", 2),
    ("mean_feature_count_error", "feature-count error", 2),
)
#: How a model acts in an evaluation: its own moves, or planning whole paths (``--plan``).
ACTINGS = ("policy", "plan")
#: What the manifest keeps of each episode of the evaluations on :data:`CHECKED_EPISODES`
#: test scenarios, which tests/algos/test_shipped_models.py replays.
EPISODE_KEYS = (
    "seed",
    "success",
    "collision",
    "timeout",
    "steps",
    "path_length",
    "min_human_distance",
    "distance_metric",
    "feature_count_error",
)
#: The test scenarios whose episodes the manifest keeps (the first of the test split).
CHECKED_EPISODES = 20


@dataclass(frozen=True)
class ShippedModel:
    """One manifest entry.

    :param name: ``crowdnav/<set>/<learner>``.
    :param set: the test set it was trained for (its dataset) and evaluated on.
    :param learner: the trainer kind (``crowdnav train KIND``).
    :param model_class: the class that loads it (``SeqGAIL``).
    :param path: the model file.
    :param entry: the whole manifest entry (commands, seed, dataset, figures).
    """

    name: str
    set: str
    learner: str
    model_class: str
    path: Path
    entry: dict[str, Any]

    def figures(self, acting: str = "policy", episodes: int = 20) -> dict[str, float] | None:
        """The recorded figures of ``acting`` on the first ``episodes`` test scenarios."""
        found = self.entry.get("evaluations", {}).get(acting, {}).get(str(episodes))
        return None if found is None else dict(found["figures"])

    def evaluations(self) -> list[tuple[str, int, dict[str, Any]]]:
        """(acting, episodes, evaluation) of every recorded evaluation, most episodes first."""
        out = [
            (acting, int(n), e)
            for acting in ACTINGS
            for n, e in self.entry.get("evaluations", {}).get(acting, {}).items()
        ]
        return sorted(out, key=lambda t: (ACTINGS.index(t[0]), -t[1]))


def read_manifest(path: Path = MANIFEST) -> dict[str, dict[str, Any]]:
    """The manifest's entries by name ({} when there is no manifest)."""
    if not path.is_file():
        return {}
    data = json.loads(path.read_text())
    if not isinstance(data, dict) or data.get("format") != MANIFEST_FORMAT:
        raise ValueError(f"{path} is not a models manifest of format {MANIFEST_FORMAT}")
    return dict(data["models"])


def _manifest() -> dict[str, dict[str, Any]]:
    return read_manifest()  # read at each use: a few kB, and the training script rewrites it


def shipped_names() -> list[str]:
    """The names of the shipped models, sorted."""
    return sorted(_manifest())


def looks_like_name(text: Any) -> bool:
    """Whether ``text`` has the form of a shipped model's name (``crowdnav/<set>/<learner>``,
    no file suffix)."""
    if not isinstance(text, str):
        return False
    parts = text.split("/")
    return len(parts) == 3 and parts[0] == DOMAIN and all(parts) and "." not in parts[2]


def shipped_model(name: str) -> ShippedModel:
    """The shipped model ``name`` (``ValueError`` listing the shipped names otherwise)."""
    entries = _manifest()
    if name not in entries:
        raise ValueError(
            f"no shipped model {name!r} (and no file of that name); shipped: "
            f"{', '.join(shipped_names()) or 'none'} (crowdnav models list)"
        )
    e = entries[name]
    return ShippedModel(name, e["set"], e["learner"], e["class"], MODELS_DIR / e["file"], e)


def _exists(path: str | os.PathLike, suffix: str) -> bool:
    """Whether ``path`` names a file as SB3 finds one (``.suffix`` appended when missing)."""
    p = os.fspath(path)
    return os.path.exists(p) or os.path.exists(f"{p}.{suffix}")


def shipped_file(path: Any, loader: type | None = None, suffix: str = "zip") -> Any:
    """``path`` unchanged, unless it is a shipped model's name and no file: then its file.

    :param loader: the class whose ``load`` asks: ``ValueError`` unless the model is one of
        its (``BC.load("crowdnav/room/seqgail")``).
    :raises ValueError: a name of that form that is neither a file nor shipped (the shipped
        names listed), or a model of another class.
    """
    if not looks_like_name(path) or _exists(path, suffix):
        return path
    model = shipped_model(path)
    if loader is not None and model.model_class not in {c.__name__ for c in loader.__mro__}:
        raise ValueError(
            f"{model.name} is a shipped {model.model_class} model ({model.learner}); load it "
            f"with {model.model_class}.load({model.name!r}), not {loader.__name__}.load"
        )
    return model.path


def figures_of(rows: list[dict[str, Any]]) -> dict[str, float]:
    """The manifest's figures (:data:`FIGURES`) of per-episode evaluation rows."""
    from crowdnav_env.evaluation import summarize_comparison

    summary = summarize_comparison(rows)
    return {key: float(summary[key]) for key, _, _ in FIGURES}


def episodes_of(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """What the manifest keeps of each episode (:data:`EPISODE_KEYS`)."""
    return [{k: r[k] for k in EPISODE_KEYS} for r in rows]


def _cell(figures: dict[str, float] | None, key: str, decimals: int) -> str:
    return "-" if figures is None or key not in figures else f"{figures[key]:.{decimals}f}"


def markdown(episodes: int = 100) -> str:
    """The shipped models' figures on the first ``episodes`` test scenarios (the table of
    docs/saving.md, one row per model and way of acting), with the training time."""
    keys = ("success_rate", "collision_rate", "mean_path_length", "mean_distance_metric")
    cols = [(k, h, d) for k, h, d in FIGURES if k in keys]
    lines = [
        "| name | acting | scenarios | " + " | ".join(h for _, h, _ in cols) + " | train (s) |",
        "|---|---|---:|" + "---:|" * len(cols) + "---:|",
    ]
    for name in shipped_names():
        m = shipped_model(name)
        for acting in ACTINGS:
            f = m.figures(acting, episodes)
            if f is None:
                continue
            cells = " | ".join(_cell(f, k, d) for k, _, d in cols)
            train = f"{m.entry['train_wall_s']:.0f}"
            lines.append(f"| `{name}` | {acting} | {episodes} | {cells} | {train} |")
    return "\n".join(lines)


def summary_lines() -> list[str]:
    """What ``crowdnav models list`` prints: each name, its file, how it was trained and its
    recorded figures."""
    out = []
    for name in shipped_names():
        m = shipped_model(name)
        e = m.entry
        size = m.path.stat().st_size / 1e6 if m.path.is_file() else float("nan")
        out.append(f"{name}  ({m.model_class}, {size:.2f} MB, {m.path})")
        out.append(f"  trained: {e['train_command']}  ({e['train_wall_s']:.0f} s)")
        for acting, n, ev in m.evaluations():
            f = ev["figures"]
            out.append(
                f"  {acting:<6} {n:>3} test scenarios: success {f['success_rate']:.2f}, "
                f"collision {f['collision_rate']:.2f}, distance metric "
                f"{f['mean_distance_metric']:.2f} m  ({ev['command']})"
            )
    return out
