"""The docs stay usable: no citation of the specification digest that is not in the repository
(cite S1-S3 or a project document, docs/sources.md), a README of at most 250 lines, and relative
links in README.md and docs/ that resolve (files, and heading anchors in Markdown files)."""
from __future__ import annotations

import re
import subprocess
from pathlib import Path
from typing import Dict, Iterator, List, Set

import pytest

ROOT = Path(__file__).resolve().parents[1]
README_MAX_LINES = 250

# Built from parts so that this file does not match itself.
_DIGEST = "SPE" + "C"
CITATION = re.compile(rf"\b{_DIGEST}(?:\.md|\s*§|\s*&sect;|\s+\d)")
# documents of the project's brief that live beside the checkout, not in it
OUTSIDE = re.compile(r"\.\./" + "shared/|\\b(?:TOOL" + "CHAIN|ARCHI" + "TECTURE)\\.md")
LINK = re.compile(r"(?<!!)\[[^\]]*\]\(([^)\s]+)\)|!\[[^\]]*\]\(([^)\s]+)\)")
HTML_ID = re.compile(r"""<a\s+(?:id|name)=["']([^"']+)["']""")


def tracked_files() -> List[Path]:
    """The files git tracks (the checkout's own files only, not build output)."""
    try:
        out = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError):
        pytest.skip("not a git checkout")
    return [ROOT / p for p in out.decode().split("\0") if p]


def text_of(path: Path) -> str | None:
    """The file as UTF-8 text, or None for binary files (a NUL byte, or not UTF-8)."""
    try:
        data = path.read_bytes()
    except OSError:
        return None
    if b"\0" in data:
        return None
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        return None


def test_no_citation_of_the_digest_outside_the_repository():
    hits = []
    for path in tracked_files():
        text = text_of(path)
        if text is None:
            continue
        for n, line in enumerate(text.splitlines(), 1):
            if CITATION.search(line):
                hits.append(f"{path.relative_to(ROOT)}:{n}: {line.strip()[:120]}")
    assert not hits, ("cite the source (S1/S2/S3 with its section, equation or table) or a project "
                      "document (docs/sources.md) instead:\n" + "\n".join(hits))


def test_no_pointer_to_documents_beside_the_checkout():
    hits = [f"{path.relative_to(ROOT)}:{n}" for path in tracked_files() if (text := text_of(path)) is not None
            for n, line in enumerate(text.splitlines(), 1) if OUTSIDE.search(line)]
    assert not hits, "these documents are not in the repository; say what they say instead:\n" + "\n".join(hits)


def test_committed_nets_metadata_cites_no_digest():
    """The ONNX nets are binary: their metadata texts are searched in the raw bytes."""
    hits = [str(p.relative_to(ROOT)) for p in tracked_files() if p.suffix == ".onnx"
            and CITATION.search(p.read_bytes().decode("latin-1"))]
    assert not hits, "relabel them: python3 -m neurocosim.nn.relabel (see its docstring): " + ", ".join(hits)


def test_citation_pattern_detects_what_it_must():
    for bad in (f"({_DIGEST} §4.2)", f"{_DIGEST}.md Table C.1", f"{_DIGEST} 12.3 defaults", f"{_DIGEST} &sect;1.8"):
        assert CITATION.search(bad), bad
    for fine in ("S1 §4.2", "docs/sources.md D3", f"python -m neurocosim.check.child {_DIGEST}.json"):
        assert not CITATION.search(fine), fine


def test_readme_is_short():
    n = len((ROOT / "README.md").read_text(encoding="utf-8").splitlines())
    assert n <= README_MAX_LINES, f"README.md has {n} lines (at most {README_MAX_LINES}); move detail to docs/"


def slug(heading: str) -> str:
    """GitHub's anchor of a Markdown heading."""
    text = re.sub(r"`|\*\*|\*", "", heading.strip().lower())
    text = re.sub(r"\[([^\]]*)\]\([^)]*\)", r"\1", text)
    return re.sub(r"[^\w\- ]", "", text).replace(" ", "-")


def anchors(path: Path, cache: Dict[Path, Set[str]]) -> Set[str]:
    if path not in cache:
        text = path.read_text(encoding="utf-8")
        found: Set[str] = set(HTML_ID.findall(text))
        seen: Dict[str, int] = {}
        in_code = False
        for line in text.splitlines():
            if line.startswith("```"):
                in_code = not in_code
            elif not in_code and line.startswith("#"):
                s = slug(line.lstrip("#"))
                k = seen.get(s, 0)
                seen[s] = k + 1
                found.add(s if k == 0 else f"{s}-{k}")
        cache[path] = found
    return cache[path]


def markdown_links(path: Path) -> Iterator[str]:
    in_code = False
    for line in path.read_text(encoding="utf-8").splitlines():
        if line.startswith("```"):
            in_code = not in_code
            continue
        if in_code:
            continue
        for m in LINK.finditer(re.sub(r"`[^`]*`", "", line)):
            yield m.group(1) or m.group(2)


def docs_to_check() -> List[Path]:
    return [ROOT / "README.md"] + sorted((ROOT / "docs").rglob("*.md"))


@pytest.mark.parametrize("doc", docs_to_check(), ids=lambda p: str(p.relative_to(ROOT)))
def test_relative_links_resolve(doc: Path):
    cache: Dict[Path, Set[str]] = {}
    broken = []
    for target in markdown_links(doc):
        if re.match(r"[a-z][a-z0-9+.-]*:", target):          # http:, https:, mailto:
            continue
        file_part, _, anchor = target.partition("#")
        dest = (doc.parent / file_part).resolve() if file_part else doc
        if not dest.exists():
            broken.append(f"{target}: no such file")
        elif anchor and dest.suffix == ".md" and anchor not in anchors(dest, cache):
            broken.append(f"{target}: no heading or id '{anchor}' in {dest.relative_to(ROOT)}")
    assert not broken, f"{doc.relative_to(ROOT)}:\n" + "\n".join(broken)


def test_link_checker_can_fail(tmp_path: Path):
    doc = tmp_path / "a.md"
    doc.write_text("# Title here\n\n[ok](#title-here) [bad](missing.md) [bad anchor](#nope)\n", encoding="utf-8")
    targets = list(markdown_links(doc))
    assert targets == ["#title-here", "missing.md", "#nope"]
    assert "title-here" in anchors(doc, {}) and "nope" not in anchors(doc, {})
    assert not (tmp_path / "missing.md").exists()


def test_outside_pattern_detects_what_it_must():
    for bad in (".." + "/shared/seeds/x.pdf", "see TOOL" + "CHAIN.md", "ARCHI" + "TECTURE.md's plan"):
        assert OUTSIDE.search(bad), bad
    for good in ("docs/architecture.md", "the toolchain", "shared helpers"):
        assert not OUTSIDE.search(good), good
