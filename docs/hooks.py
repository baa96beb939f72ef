"""MkDocs hooks: the pages generated from the repository at build time (none of them is committed).

- ``index.md``: the README, its ``docs/`` links made relative to the site;
- ``reference/config.md``: every section and field of the run configuration, from the typed config
  dataclasses and their field docstrings (read from the source: the docstrings are the documentation);
- ``reference/cli.md``: every command's ``--help``;
- ``results/<grid>.md``: each committed ``results/<grid>/report.md`` with its plots; links into ``cells/`` and
  other repository files become plain paths;
- ``reports.md``: the list of those reports;
- the committed figures and videos under ``results/`` that a page shows (``![..](../results/...)`` or
  ``src="../results/..."`` in ``docs/``, ``results/...`` in the README), copied to the same path in the site,
  so each page reads right both on GitHub and on the site.
"""

from __future__ import annotations

import ast
import dataclasses
import inspect
import re
import subprocess
import sys
import tomllib
import typing
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from mkdocs.structure.files import File, Files

ROOT = Path(__file__).resolve().parents[1]


def on_files(files: Files, config: dict) -> Files:
    readme = (ROOT / "README.md").read_text()
    files.append(File.generated(config, "index.md", content=readme.replace("](docs/", "](")))
    files.append(File.generated(config, "reference/config.md", content=config_reference()))
    files.append(File.generated(config, "reference/cli.md", content=cli_reference()))
    # the listing is reports.md, not results/index.md: that would take results.md's URL (results/) from it
    listing = ["# Results pages\n", "Each grid's report as `mjswarm-ablate` wrote it (`results/<grid>/report.md`); "
               "the story of each is on [Results](results.md).\n"]
    for report in sorted(ROOT.glob("results/*/report.md")):
        grid = report.parent.name
        text, images = _site_links(report.read_text(), report.parent)
        files.append(File.generated(config, f"results/{grid}.md", content=text))
        for image in images:
            png = (report.parent / image).read_bytes()
            files.append(File.generated(config, f"results/{grid}/{image}", content=png))
        listing.append(f"- [{grid}](results/{grid}.md)")
    files.append(File.generated(config, "reports.md", content="\n".join(listing) + "\n"))
    pages = [readme, *(page.read_text() for page in sorted((ROOT / "docs").glob("*.md")))]
    for target in sorted({t for text in pages for t in MEDIA.findall(text)}):
        if files.get_file_from_path(target) is None:
            files.append(File.generated(config, target, content=(ROOT / target).read_bytes()))
    return files


# a figure or video under results/ that a page shows: ![alt](results/...) or src="results/..." (from docs/: ../)
MEDIA = re.compile(r'(?:\]\(|src=")(?:\.\./)?(results/[^)"\s]+\.(?:png|svg|gif|mp4|webm))')


def on_page_markdown(markdown: str, page, config: dict, files: Files) -> str:
    """docs/ pages point at ``../results/...`` (right on GitHub); on the site those files sit at ``results/``.
    MkDocs resolves a markdown link from the page's source file, but leaves raw HTML's ``src`` to the browser,
    which resolves it from the page's URL (``results/`` for results.md)."""
    up = "../" * page.url.count("/")
    markdown = re.sub(r"\]\(\.\./results/", "](results/", markdown)
    return re.sub(r'src="(?:\.\./)?results/', f'src="{up}results/', markdown)


def _site_links(text: str, folder: Path) -> tuple[str, list[str]]:
    """A report's markdown for the site: its images kept (copied beside it), other relative links as paths."""
    images: list[str] = []

    def image(match: re.Match) -> str:
        alt, target = match.group(1), match.group(2)
        if (folder / target).is_file():
            images.append(target)
            return f"![{alt}]({folder.name}/{target})"
        return f"`{target}`"

    text = re.sub(r"!\[([^\]]*)\]\(([^)\s]+)\)", image, text)
    text = re.sub(r"(?<!!)\[([^\]]+)\]\((?!https?://)([^)\s]+)\)", lambda m: f"{m.group(1)} (`{m.group(2)}`)", text)
    return text, images


# ---------------------------------------------------------------------------------------- configuration
def _field_docs(cls: type) -> dict[str, str]:
    """Field name -> the docstring under it in the class body."""
    tree = ast.parse(inspect.getsource(cls))
    body = tree.body[0].body
    docs = {}
    for node, after in zip(body, body[1:] + [None], strict=True):
        if isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name) and isinstance(after, ast.Expr) \
                and isinstance(after.value, ast.Constant) and isinstance(after.value.value, str):
            docs[node.target.id] = inspect.cleandoc(after.value.value)
    return docs


def _sections(cls: type, prefix: str, out: list[str], seen: set[type], names: str = "") -> None:
    from mjswarm.typedconfig import tagged_section, to_dict

    if cls in seen:
        return
    seen.add(cls)
    hints = typing.get_type_hints(cls)
    docs = _field_docs(cls)
    default = cls()
    nested = []
    rows = []
    for f in dataclasses.fields(cls):
        tp = hints[f.name]
        spec = tagged_section(f)
        if spec is not None:  # one section per registered class, named by the tag values that pick it
            tag, choices, _ = spec
            for option in dict.fromkeys(choices.values()):
                picked = ", ".join(f"`{tag}: {k}`" for k, v in choices.items() if v is option)
                nested.append((f.name, option, picked))
            continue
        if dataclasses.is_dataclass(tp):
            nested.append((f.name, tp, ""))
            continue
        value = to_dict(getattr(default, f.name))
        doc = " ".join(docs.get(f.name, "").split()).replace("|", "\\|")
        rows.append(f"| `{prefix}{f.name}` | `{_type_name(tp)}` | `{value!r}` | {doc} |".replace("\n", " "))
    title = prefix.rstrip(".") or "(top level)"
    summary = " ".join(inspect.cleandoc(cls.__doc__ or "").split())
    chosen = f" when {names}" if names else ""
    out.append(f"## `{title}`{chosen}\n\n{summary} (`{cls.__module__}.{cls.__name__}`)\n")
    if rows:
        out.append("| key | type | default | meaning |\n| --- | --- | --- | --- |\n" + "\n".join(rows) + "\n")
    for name, tp, picked in nested:
        _sections(tp, f"{prefix}{name}.", out, seen, picked)


def _type_name(tp: object) -> str:
    name = getattr(tp, "__name__", None)
    return name if name and not getattr(tp, "__args__", None) else str(tp).replace("typing.", "")


def config_reference() -> str:
    from mjswarm.config import Config

    out = ["# Configuration reference\n",
           "Generated from the typed configuration dataclasses and the docstring under each field. A run "
           "config is YAML over these defaults (`base: other.yaml` merges a file underneath); every key is "
           "also a `--set a.b=c` override. Unknown keys fail with the nearest valid name, out-of-range values "
           "with the field and its allowed values, before any work starts.\n"]
    _sections(Config, "", out, set())
    return "\n".join(out)


# ---------------------------------------------------------------------------------------- commands
def cli_reference() -> str:
    scripts = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["scripts"]
    bindir = Path(sys.executable).parent

    def help_text(name: str) -> str:
        exe = bindir / name
        command = [str(exe)] if exe.exists() else [sys.executable, "-c",
                                                     f"import sys; from {scripts[name].replace(':', ' import ')}; "
                                                     "sys.argv[0] = '" + name + "'; sys.exit(main())"]
        return subprocess.run([*command, "--help"], capture_output=True, text=True, timeout=300).stdout

    with ThreadPoolExecutor(4) as pool:  # each command imports the package: start them together
        texts = list(pool.map(help_text, scripts))
    out = ["# Command reference\n", "Every command's `--help`, generated when the site is built.\n"]
    out += [f"## `{name}`\n\n```text\n{text.rstrip()}\n```\n" for name, text in zip(scripts, texts, strict=True)]
    return "\n".join(out)
