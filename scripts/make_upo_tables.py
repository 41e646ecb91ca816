"""Write the UPO data rule's exclusions and the RRT* inputs' scans, and print them.

    python scripts/make_upo_tables.py [--check]

Writes ``crowdnav_env/data/upo_derived/excluded.csv`` (file, reason) and ``scans.csv``
(file, scan) from :mod:`crowdnav_env.scenarios.upo_labels`; ``--check`` writes nothing and
fails when the committed tables differ from what the rule finds.
"""

from __future__ import annotations

import argparse
import collections
import sys

from crowdnav_env.scenarios import upo, upo_labels


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--check", action="store_true", help="compare with the committed tables")
    args = p.parse_args()
    if args.check:
        reasons, scans = upo_labels.exclusion_reasons(), upo_labels.scan_groups()
        same = reasons == upo.excluded_files() and scans == upo_labels.read_scans()
        print("the committed tables match the rule" if same else "the committed tables DIFFER")
        return 0 if same else 1
    reasons, scans = upo_labels.write_excluded(), upo_labels.write_scans()
    print(f"{len(reasons)} excluded ({upo.EXCLUDED_CSV}):")
    for file, reason in reasons.items():
        print(f"  {file}: {reason}")
    sizes = collections.Counter(scans.values())
    print(f"{len(sizes)} scans of the RRT* inputs ({upo_labels.SCANS_CSV}):")
    print("  sizes by scan:", [sizes[k] for k in sorted(sizes)])
    return 0


if __name__ == "__main__":
    sys.exit(main())
