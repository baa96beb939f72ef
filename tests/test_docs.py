"""The documentation site builds with no warning, and the README stays an entry page that links every page."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
GENERATED = ["reference/config.md", "reference/cli.md", "reports.md"]
"""Pages docs/hooks.py writes at build time."""


def test_readme_is_an_entry_page_linking_every_page():
    readme = (ROOT / "README.md").read_text()
    assert len(readme.splitlines()) <= 200
    linked = set(re.findall(r"\]\(docs/([^)#]+)\)", readme))
    pages = {p.relative_to(ROOT / "docs").as_posix() for p in (ROOT / "docs").rglob("*.md")}
    assert pages | set(GENERATED) <= linked, sorted(pages | set(GENERATED) - linked)


def test_mkdocs_build_is_strict_clean(tmp_path):
    mkdocs = Path(sys.executable).parent / "mkdocs"
    if not mkdocs.exists():
        pytest.skip("mkdocs is not installed (scripts/setup.sh installs it)")
    proc = subprocess.run([str(mkdocs), "build", "--strict", "-d", str(tmp_path / "site")], cwd=ROOT,
                          capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr[-3000:]
    site = tmp_path / "site"
    config = (site / "reference" / "config" / "index.html").read_text()
    assert "env.mujoco.workers" in config and "train.max_worker_restarts" in config  # every section, generated
    assert "mjswarm-ablate" in (site / "reference" / "cli" / "index.html").read_text()
    grids = sorted(p.parent.name for p in ROOT.glob("results/*/report.md"))
    assert grids and all((site / "results" / g / "index.html").is_file() for g in grids)
    assert (site / "results" / "fidelity_scratch" / "ladder.png").is_file()  # a report's plots come along
    results = (site / "results" / "index.html").read_text()  # docs/results.md, not a generated page in its place
    assert "The thesis's table with trained policies" in results
    for video in re.findall(r'<video src="([^"]+)"', results):  # raw HTML: resolved from the page's URL
        assert (site / "results" / video).resolve().is_file(), video
    assert re.findall(r'<video src="([^"]+)"', results)
    assert (site / "results" / "media" / "thesis_rich_kinematic_strip.png").is_file()  # a page's figures too


def test_the_readme_score_table_is_the_committed_bench():
    """Every cell of the README's score table is the IQM that results/benchmark/scores.md holds for that task and
    policy, and every normalised interval the README quotes is one of its over-task rows: a re-run bench that
    changes a number fails here until the README follows."""
    readme = (ROOT / "README.md").read_text()
    scores = (ROOT / "results" / "benchmark" / "scores.md").read_text()
    header, *rows = [line for line in readme.splitlines() if line.startswith("| ")]
    names = [c.strip() for c in header.strip("|").split("|")][1:]
    policy = {n: n.lower().replace("benchmarl ", "benchmarl-") for n in names}
    sections = {m.group(1): m.group(2) for m in re.finditer(r"^## (\S+)\n(.*?)(?=^## |\Z)", scores, re.S | re.M)}
    checked = 0
    for row in rows[1:]:
        cells = [c.strip() for c in row.strip("|").split("|")]
        task = cells[0].strip("`")
        if task not in sections:
            continue
        for name, value in zip(names, cells[1:], strict=True):
            found = re.search(rf"^\| {re.escape(policy[name])} \| [^|]+ \| ([-\d.]+) \[", sections[task], re.M)
            assert found, (task, name)
            assert value == found.group(1), (task, name, value, found.group(1))
            checked += 1
    assert checked >= 6 * len(names)
    over = scores.split("## Over tasks", 1)[1].split("\n## ", 1)[0]
    score_section = readme.split("| task |", 1)[1].split("\n## ", 1)[0]
    quoted = re.findall(r"\d\.\d\d \[-?\d\.\d\d, \d\.\d\d\]", score_section)
    assert quoted and all(q in over for q in quoted), [q for q in quoted if q not in over]


@pytest.mark.parametrize("page", ["README.md", "docs/howto.md"])
def test_the_python_snippets_run(page):
    """Every ```python block of the entry page and the how-to runs as written (each in a fresh namespace)."""
    blocks = re.findall(r"^```python\n(.*?)^```", (ROOT / page).read_text(), re.S | re.M)
    assert blocks
    for block in blocks:
        namespace: dict = {}
        exec(compile(block, f"{page} snippet", "exec"), namespace)  # noqa: S102 - the docs' own code
