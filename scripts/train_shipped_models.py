"""Train the models that ship with the package and record their test-set figures.

    python scripts/train_shipped_models.py                      # every set, both learners
    python scripts/train_shipped_models.py --sets room --learners seqgail --episodes 20

For each (test set, learner) it runs what ``crowdnav train LEARNER --demos DATASET --seed 0
--preset quick --slim`` runs (the benchmark's quick budgets, the set's shipped 200
demonstrations), copies the slim model and its json to
``seqgail_algo/models/crowdnav/<set>/<learner>.zip`` (+ ``.json``), evaluates it as ``crowdnav
evaluate NAME`` does, acting by itself and planning (``--plan``), on the first 20 test
scenarios and on the first ``--episodes``, and writes its entry of
``seqgail_algo/models/manifest.json`` (commands, seed, dataset, figures; the 20 scenarios'
episodes, which tests/algos/test_shipped_models.py replays). One process, one torch thread;
the expert's reference runs are cached under ``--work``.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import shlex
import shutil
import sys
import time
import zipfile
from pathlib import Path
from typing import Any

import torch

from seqgail_algo.benchmark.commands import evaluation, train
from seqgail_algo.benchmark.sets import DEFAULT_SETS, get_set
from seqgail_algo.models import (
    ACTINGS,
    CHECKED_EPISODES,
    DOMAIN,
    MANIFEST,
    MANIFEST_FORMAT,
    MODELS_DIR,
    episodes_of,
    figures_of,
    read_manifest,
)

LEARNERS = ("bc-lstm", "seqgail")
SEED = 0
PRESET = "quick"


def train_command(learner: str, demos: str) -> str:
    """The ``crowdnav train`` line that trains the shipped model (``DIR``: any folder)."""
    words = ["crowdnav", "train", learner, "--demos", demos, "--seed", str(SEED)]
    return shlex.join([*words, "--preset", PRESET, "--slim", "--out", "DIR"])


def evaluate_command(name: str, episodes: int, acting: str) -> str:
    """The ``crowdnav evaluate`` line that measures a recorded evaluation."""
    plan = ["--plan"] if acting == "plan" else []
    return shlex.join(["crowdnav", "evaluate", name, "--episodes", str(episodes), *plan])


def sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def write_manifest(entries: dict[str, dict[str, Any]]) -> None:
    """The manifest with ``entries``, written atomically."""
    data = {"format": MANIFEST_FORMAT, "models": dict(sorted(entries.items()))}
    text = json.dumps(data, indent=1)
    tmp = MANIFEST.with_name(f".tmp-{MANIFEST.name}")
    tmp.write_text(text + "\n")
    os.replace(tmp, MANIFEST)


def rounds_of(path: Path) -> dict[str, Any]:
    """The adversarial rounds a saved SeqGAIL ran and the one its validation selection kept
    (0: the pre-training, BC-LSTM; None for BC-LSTM itself), read from the zip's data."""
    with zipfile.ZipFile(path) as z:
        data = json.loads(z.read("data"))
    return {"rounds": data.get("_rounds"), "selected_round": data.get("selected_round")}


def train_one(set_name: str, learner: str, work: Path) -> tuple[Path, dict[str, Any]]:
    """Train one model into ``work``, copy it into the package; its file and training record."""
    tset = get_set(set_name)
    started = time.perf_counter()
    path, info = train(
        learner,
        work / set_name / learner,
        demos=tset.demos,
        seed=SEED,
        preset=PRESET,
        progress_bar=False,
        slim=True,
    )
    wall = time.perf_counter() - started
    target = MODELS_DIR / DOMAIN / set_name / f"{learner}.zip"
    target.parent.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(path, target)
    shutil.copyfile(path.with_suffix(".json"), target.with_suffix(".json"))
    record = {
        "set": set_name,
        "learner": learner,
        "class": "SeqGAIL",  # bc-lstm is SeqGAIL's pre-training, saved by SeqGAIL
        "file": target.relative_to(MODELS_DIR).as_posix(),
        "bytes": target.stat().st_size,
        "sha256": sha256(target),
        "dataset": tset.demos,
        "seed": SEED,
        "env_id": info.env_id,
        "env_kwargs": info.env_kwargs,
        "budget": info.budget,
        **rounds_of(target),
        "train_command": train_command(learner, tset.demos),
        "train_wall_s": round(info.train_wall_s, 1),
        "process_wall_s": round(wall, 1),
        "trained": time.strftime("%Y-%m-%d"),
        "torch": torch.__version__,
    }
    return target, record


def evaluate_one(
    name: str, path: Path, set_name: str, episodes: int, acting: str, work: Path
) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    """One recorded evaluation of the model ``name`` (its file ``path``, not in the manifest
    yet): its command, figures (and episodes on the checked 20), and its rows."""
    seeds = get_set(set_name).seeds(episodes)
    started = time.perf_counter()
    plan: dict[str, Any] | None = {} if acting == "plan" else None
    e = evaluation(path, set_name, seeds, work / set_name, progress_bar=False, plan=plan)
    out: dict[str, Any] = {
        "command": evaluate_command(name, episodes, acting),
        "test_seeds": [seeds[0], seeds[-1]],
        "figures": figures_of(e.rows),
        "expert_success_rate": figures_of(e.expert_rows)["success_rate"],
        "wall_s": round(time.perf_counter() - started, 1),
    }
    if episodes == CHECKED_EPISODES:
        out["episodes"] = episodes_of(e.rows)
    return out, e.rows


def ship(set_name: str, learner: str, args: argparse.Namespace) -> dict[str, Any]:
    """Train, copy and evaluate one model; its manifest entry."""
    name = f"{DOMAIN}/{set_name}/{learner}"
    print(f"[{name}] training ({train_command(learner, get_set(set_name).demos)})", flush=True)
    path, entry = train_one(set_name, learner, args.work)
    print(f"[{name}] trained in {entry['train_wall_s']:.0f} s, {entry['bytes']:,} B", flush=True)
    entry["evaluations"] = {}
    for acting in ACTINGS if args.plan else ACTINGS[:1]:
        first: list[dict[str, Any]] = []  # the first rows of the longest run
        for n in sorted({CHECKED_EPISODES, args.episodes}, reverse=True):  # expert runs once
            ev, rows = evaluate_one(name, path, set_name, n, acting, args.work)
            entry["evaluations"].setdefault(acting, {})[str(n)] = ev
            f = ev["figures"]
            same = episodes_of(rows) == episodes_of(first[:n])
            same_text = f", the same as the longer run's: {same}" if first else ""
            print(
                f"[{name}] {acting} on {n} test scenarios: success {f['success_rate']:.2f}, "
                f"distance metric {f['mean_distance_metric']:.3f} m "
                f"({ev['wall_s']:.0f} s{same_text})",
                flush=True,
            )
            first = first or rows
    entry["script"] = shlex.join(["python", "scripts/train_shipped_models.py", *args.argv])
    return entry


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--sets", nargs="+", default=list(DEFAULT_SETS), choices=DEFAULT_SETS)
    p.add_argument("--learners", nargs="+", default=list(LEARNERS), choices=LEARNERS)
    p.add_argument("--episodes", type=int, default=100, help="test scenarios (default: 100)")
    p.add_argument("--no-plan", dest="plan", action="store_false", help="skip --plan figures")
    p.add_argument("--work", type=Path, default=Path("results/shipped-models"))
    args = p.parse_args(argv)
    args.argv = sys.argv[1:] if argv is None else list(argv)
    if args.episodes < CHECKED_EPISODES:
        p.error(f"--episodes must be at least {CHECKED_EPISODES}")
    torch.set_num_threads(1)
    started = time.perf_counter()
    for set_name in args.sets:
        for learner in args.learners:
            entries = read_manifest()
            entries[f"{DOMAIN}/{set_name}/{learner}"] = ship(set_name, learner, args)
            write_manifest(entries)
    print(f"wrote {MANIFEST} in {time.perf_counter() - started:.0f} s", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
