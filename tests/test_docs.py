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
