"""Measure the UPO parser: every input image parsed, made a scenario and drawn back.

    python scripts/upo_redraw_iou.py

Prints, per set and over all inputs, the mean and minimum IoU of the people's pixels (discs
and triangles), the goal's, the obstacles' and the triangles' alone
(:func:`crowdnav_env.scenarios.upo.redraw_iou`), and the obstacle rectangles per scene.
"""

from __future__ import annotations

import collections

import numpy as np

from crowdnav_env.scenarios import upo, upo_labels


def main() -> None:
    every: dict[str, list[float]] = collections.defaultdict(list)
    for s in upo.SETS:
        ious: dict[str, list[float]] = collections.defaultdict(list)
        for name in upo.set_images(s, keep_excluded=True):
            image = upo.read_image(upo_labels.image_path(s, name))
            for k, v in upo.redraw_iou(image).items():
                ious[k].append(v)
            ious["rectangles"].append(len(upo.parse_image(image).rectangles))
        for k, v in ious.items():
            every[k] += v
        _report(s, ious)
    _report("all", every)


def _report(label: str, ious: dict[str, list[float]]) -> None:
    parts = [
        f"{k} mean {np.mean(v):.4f} min {np.min(v):.4f}"
        if k != "rectangles"
        else f"rectangles mean {np.mean(v):.0f} max {np.max(v):.0f}"
        for k, v in ious.items()
    ]
    print(f"{label} ({len(ious['goal'])} inputs): " + "; ".join(parts), flush=True)


if __name__ == "__main__":
    main()
