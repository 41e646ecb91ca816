"""Copy the UPO scans and the FCN authors' trained networks into crowdnav_env/data/upo/.

    python scripts/import_upo_data.py PATH/TO/upo_fcn_learning

PATH is a checkout of https://github.com/robotics-upo/upo_fcn_learning (BSD 3-clause). The
files are copied byte for byte. Their names lose the ':' of the originals (a time stamp),
which some file systems refuse, and ``manifest.csv`` maps each copy to its original path
with its sha256. The commit is read from the checkout's git metadata.
"""

from __future__ import annotations

import csv
import hashlib
import shutil
import subprocess
import sys
from pathlib import Path

OUT = Path(__file__).resolve().parents[1] / "crowdnav_env" / "data" / "upo"
#: (source folder in the repository, destination folder under OUT).
FOLDERS = [
    ("scripts/prediction_test/input_test_500", "scans/rrt_test_500/input"),
    ("scripts/prediction_test/labels_test_500", "scans/rrt_test_500/labels"),
    *(
        (f"scripts/prediction_test/{kind}_set{k}", f"scans/human_set{k}/{out}")
        for k in (1, 2, 3)
        for kind, out in (("input", "input"), ("labels", "labels"))
    ),
]
FILES = [
    ("LICENSE", "LICENSE"),
    ("scripts/TrainedNets/trained_with_RRT_paths/my_model.h5", "models/rrt_paths/my_model.h5"),
    *(
        (
            f"scripts/TrainedNets/trained_with_real_trajs/set{k}/norm_5/{name}",
            f"models/human_set{k}/{name}",
        )
        for k in (1, 2, 3)
        for name in ("my_model.h5", "test_metrics.txt")
    ),
    *(
        (f"maps/{m}.{ext}", f"maps/{m}.{ext}")
        for m in ("centre_sportif", "elderly_center", "upo_45", "uva_demo")
        for ext in ("pgm", "yaml")
    ),
]


def main() -> None:
    src = Path(sys.argv[1])
    pairs = [
        (p, Path(dst) / p.name.replace(":", "-"))
        for folder, dst in FOLDERS
        for p in sorted((src / folder).iterdir())
    ]
    pairs += [(src / a, Path(b)) for a, b in FILES]
    rows = []
    for origin, rel in pairs:
        target = OUT / rel
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(origin, target)
        digest = hashlib.sha256(target.read_bytes()).hexdigest()
        rows.append((rel.as_posix(), origin.relative_to(src).as_posix(), digest))
    with open(OUT / "manifest.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["file", "original", "sha256"])
        w.writerows(rows)
    commit = subprocess.run(
        ["git", "-C", str(src), "rev-parse", "HEAD"], capture_output=True, text=True
    )
    print(f"copied {len(rows)} files from {src} (commit {commit.stdout.strip() or 'unknown'})")


if __name__ == "__main__":
    main()
