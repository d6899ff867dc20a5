"""The project documents itself: nothing points outside the repository, and every docs/ link resolves.

Users of the package never have the out-of-repo specification files, so docstrings, env cards,
configs, README and notebooks must point to ``docs/*.md`` (or name a paper) instead.
"""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
SUFFIXES = (".py", ".md", ".ipynb", ".ini")
PAGES = ("construction.md", "hyperneat.md", "self-assembly.md", "formations.md")

# Built from pieces so that this file does not match itself.
_SPEC = "spec" + "/"
OUTSIDE = re.compile(r"(?<![A-Za-z0-9_])(?:\.\./)*(?:shared/)?" + re.escape(_SPEC) + r"|\.\./shared/")
"""A path into the out-of-repo specification: the spec folder, alone or under shared, or ../shared."""
DOCS_REF = re.compile(r"(?<![\w/.-])docs/([\w.-]+\.md)(#[\w-]+)?")
"""A reference to a docs page from anywhere in the repository, with an optional anchor."""
MD_LINK = re.compile(r"\]\(([^)\s]+)\)")


def _files() -> list[Path]:
    """The tracked files with the suffixes above (every such file if git is not at hand)."""
    try:
        out = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, check=True,
                             timeout=60).stdout.decode()
        paths = [ROOT / p for p in out.split("\0") if p]
    except (OSError, subprocess.SubprocessError):
        paths = [p for p in ROOT.rglob("*") if not any(
            part.startswith(".") or part.endswith(".egg-info") or part in ("build", "runs")
            for part in p.relative_to(ROOT).parts)]
    return sorted(p for p in paths if p.suffix in SUFFIXES and p.is_file())


def _slug(heading: str) -> str:
    """GitHub's anchor of a markdown heading."""
    return re.sub(r"[^\w\- ]", "", heading.strip().lower()).replace(" ", "-")


def _anchors(page: Path) -> set[str]:
    text = re.sub(r"```.*?```", "", page.read_text(encoding="utf-8"), flags=re.S)
    return {_slug(m.group(1)) for m in re.finditer(r"^#{1,6}\s+(.+?)\s*$", text, flags=re.M)}


def test_the_docs_pages_exist_and_the_index_links_each():
    index = (DOCS / "README.md").read_text(encoding="utf-8")
    for page in PAGES:
        assert (DOCS / page).is_file(), f"docs/{page} is missing"
        assert f"]({page})" in index, f"docs/README.md does not link {page}"


def test_nothing_outside_docs_points_to_the_out_of_repo_spec():
    found = []
    for path in _files():
        rel = path.relative_to(ROOT)
        if rel.parts[0] == "docs":
            continue
        for n, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
            if OUTSIDE.search(line):
                found.append(f"{rel}:{n}: {line.strip()[:120]}")
    assert not found, ("these lines point to specification files users do not have; point to "
                       "docs/*.md or name the paper instead:\n" + "\n".join(found))


def test_every_docs_reference_resolves():
    broken = []
    for path in _files():
        rel = path.relative_to(ROOT)
        for n, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
            for m in DOCS_REF.finditer(line):
                page, anchor = DOCS / m.group(1), m.group(2)
                if not page.is_file():
                    broken.append(f"{rel}:{n}: docs/{m.group(1)} does not exist")
                elif anchor and anchor[1:] not in _anchors(page):
                    broken.append(f"{rel}:{n}: docs/{m.group(1)} has no heading {anchor}")
    assert not broken, "\n".join(broken)


@pytest.mark.parametrize("page", ["README.md", *PAGES])
def test_links_inside_the_docs_resolve(page: str):
    path = DOCS / page
    broken = []
    for target in MD_LINK.findall(path.read_text(encoding="utf-8")):
        if re.match(r"[a-z]+:", target):  # http:, https:, mailto:
            continue
        file, _, anchor = target.partition("#")
        dest = (path.parent / file).resolve() if file else path
        if not dest.exists():
            broken.append(f"{target}: no such file")
        elif anchor and dest.suffix == ".md" and anchor not in _anchors(dest):
            broken.append(f"{target}: no such heading")
    assert not broken, f"docs/{page}: " + ", ".join(broken)
