"""`crowdnav results-page`: a docs results page generated from a benchmark run's report."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from seqgail_algo.benchmark.results_page import (
    GENERATED,
    INDEX_BEGIN,
    INDEX_END,
    parse_report,
    render_page,
    write_results_page,
)
from seqgail_algo.cli import main

ROOT = Path(__file__).resolve().parents[2]
DOCS = ROOT / "docs"
PLANNER_RUN = DOCS / "benchmark" / "2026-12-23-planner"


def _generated_pages() -> list[Path]:
    return sorted(p for p in (DOCS / "results").glob("*.md") if GENERATED in p.read_text())


def test_committed_pages_are_what_their_runs_give() -> None:
    """A generated page is not edited by hand: it is what its run's report and notes give."""
    pages = _generated_pages()
    assert PLANNER_RUN.name in {p.stem for p in pages}
    for page in pages:
        run = DOCS / "benchmark" / page.stem
        report = parse_report((run / "report.md").read_text())
        assert page.read_text() == render_page(run, page.stem, report), page.name
        assert f"[{page.stem}]({page.stem}.md)" in (DOCS / "results" / "index.md").read_text()


def test_parse_report_reads_the_tables_as_written() -> None:
    text = (PLANNER_RUN / "report.md").read_text()
    report = parse_report(text)
    assert report.command.startswith("crowdnav benchmark --preset quick --episodes 100")
    assert report.date.startswith("2026-12-23")
    assert report.machine["cpu_count"] == "2"
    assert report.figures == (
        "figures/distance_and_fc_error.png",
        "figures/distance_vs_expert_length.png",
    )
    room = {r["method"]: r for r in report.sets["Set-2 cluttered room (furniture, 5 people)"]}
    # the row of the report's own table, cell for cell
    row = next(ln for ln in text.splitlines() if ln.startswith("| seqgail+plan |"))
    cells = [c.strip() for c in row.strip("|").split("|")]
    assert room["seqgail+plan"]["success"] == cells[2]
    assert room["seqgail+plan"]["distance metric (m)"] == cells[10]


def _docs_tree(tmp_path: Path) -> Path:
    docs = tmp_path / "docs"
    (docs / "results").mkdir(parents=True)
    (docs / "results" / "index.md").write_text(
        f"# Results\n\n{INDEX_BEGIN}\n| run | what | its report |\n|---|---|---|\n"
        f"| [2026-01-01-old](2026-01-01-old.md) | old | [report](x) |\n{INDEX_END}\n\nmore\n"
    )
    (tmp_path / "mkdocs.yml").write_text(
        "nav:\n  - Results:\n      - results/index.md\n      - Run reports:\n"
        "          - old: benchmark/old/report.md\n"
    )
    return docs


def test_write_results_page_copies_the_run_and_links_it(tmp_path: Path) -> None:
    run = tmp_path / "out"
    run.mkdir()
    shutil.copy(PLANNER_RUN / "report.md", run / "report.md")
    shutil.copytree(PLANNER_RUN / "figures", run / "figures")
    (run / "notes.md").write_text("# A title\n\nSome prose.\n")
    docs = _docs_tree(tmp_path)
    for _ in range(2):  # the second run regenerates: nothing is added twice
        page = write_results_page(run, "2026-12-24-try", docs)
    text = page.read_text()
    assert text.startswith("# A title\n") and "Some prose." in text
    assert "| seqgail+plan | 3 | 0.93 ± 0.03 | 0.47 ± 0.03 | 0.73 ± 0.03 |" in text
    assert "metrics.csv" not in text  # the run had none
    copied = docs / "benchmark" / "2026-12-24-try"
    assert (copied / "figures" / "distance_and_fc_error.png").is_file()
    index = (docs / "results" / "index.md").read_text()
    assert index.count("2026-12-24-try.md") == 1
    assert index.index("2026-12-24-try") < index.index("2026-01-01-old")  # newest first
    assert index.endswith(f"{INDEX_END}\n\nmore\n")
    nav = (tmp_path / "mkdocs.yml").read_text()
    assert nav.count("results/2026-12-24-try.md") == 1
    assert nav.count("benchmark/2026-12-24-try/report.md") == 1
    assert nav.index("2026-12-24-try/report.md") < nav.index("old/report.md")


def test_bad_input_is_a_clear_error(tmp_path: Path) -> None:
    docs = _docs_tree(tmp_path)
    with pytest.raises(ValueError, match="YYYY-MM-DD-what"):
        write_results_page(PLANNER_RUN, "Planner Run", docs)
    with pytest.raises(ValueError, match=r"no report\.md"):
        write_results_page(tmp_path, "2026-12-24-x", docs)
    with pytest.raises(ValueError, match="not a report"):
        parse_report("# Something else\n")
    assert main(["results-page", str(tmp_path), "--name", "2026-12-24-x"]) == 2
