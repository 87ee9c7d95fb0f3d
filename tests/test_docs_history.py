"""README.md, docs/ and the package code speak to users about the software as it is: no issue
numbers, numbered work periods or measurements of an unnamed machine ("this machine", "~12 ns
here"); that history lives in CHANGELOG.md and the commit log.  The documents link only to files
that exist, and the figure gallery shows every figure it lists."""

import re

import pytest
from support import REPO

DOCS = [REPO / "README.md", *sorted((REPO / "docs").glob("*.md"))]
PACKAGE = sorted(p for d in ("kernels", "solver", "sweep") for p in (REPO / d).rglob("*.py"))
TOOLS = sorted([*(REPO / "bench").rglob("*.py"), *(REPO / "docs").glob("*.py")])  # shipped with the source too

UNIT = r"(?:ns|us|ms|s|min|h|KB|MB|GB|%|x|scenes/s)"
HISTORY = {
    "an issue number": re.compile(r"(?<![\w&#/])#\d+\b|\bissues? #?\d+", re.I),
    "a numbered work period": re.compile(r"\b(?:session|work period)s?[ -]\d+\b|\bthis session\b", re.I),
    "an unnamed machine": re.compile(r"\bthis machine\b|\bthe development machine\b", re.I),
    # the project's own check: git grep -i -E with exactly this pattern over README.md, docs/*.md and *.py
    "a history mark": re.compile(r"session [0-9]|session-[0-9]|issue #[0-9]+|\(issue [0-9]+\)|this machine", re.I),
    "a measurement 'here'": re.compile(
        rf"\b(?:measured|timed|tested|time|took|takes|ran) here\b|\d[\d.,]*\s*{UNIT}\b[^.;:\n]{{0,30}}\bhere\b", re.I
    ),
}


def offences(paths):
    found = []
    for path in paths:
        for n, line in enumerate(path.read_text().splitlines(), 1):
            for what, rx in HISTORY.items():
                m = rx.search(line)
                if m:
                    found.append(f"{path.relative_to(REPO)}:{n}: {what}: {m.group(0)!r}")
    return found


@pytest.mark.parametrize(
    "line, what",
    [
        ("see issue #12 for why", "an issue number"),
        ("(issues #9, #12)", "an issue number"),
        ("as in issue 14", "an issue number"),
        ("joined in session 2", "a numbered work period"),
        ("the session-1 solver", "a numbered work period"),
        ("took 1.3 s wall on this machine", "an unnamed machine"),
        ("libm's (~12 ns a call here)", "a measurement 'here'"),
        ("Measured here: 13 s", "a measurement 'here'"),
    ],
)
def test_the_patterns_catch_history(line, what):
    assert HISTORY[what].search(line)


@pytest.mark.parametrize(
    "line",
    [
        "the colour #1f77b4",
        "a killed login session: rerun it",
        "the maximum is here at the surface",
        "cells where the drying front passes",
        "### 2. Write the study",
    ],
)
def test_the_patterns_leave_plain_words_alone(line):
    assert not any(rx.search(line) for rx in HISTORY.values())


def test_readme_and_docs_carry_no_history():
    found = offences(DOCS)
    assert not found, "history in the user documents (it belongs in CHANGELOG.md):\n" + "\n".join(found)


def test_benchmark_and_docs_scripts_carry_no_history():
    found = offences(TOOLS)
    assert not found, "history in bench/ or docs/*.py (it belongs in CHANGELOG.md):\n" + "\n".join(found)


def test_package_code_carries_no_history():
    found = offences(PACKAGE)
    assert not found, "history in the package code (it belongs in CHANGELOG.md):\n" + "\n".join(found)


LINK = re.compile(r"\]\(([^)#\s]+)(?:#[^)]*)?\)")


@pytest.mark.parametrize("doc", DOCS, ids=lambda p: p.name)
def test_document_links_point_to_files_that_exist(doc):
    missing = [t for t in LINK.findall(doc.read_text()) if "://" not in t and not (doc.parent / t).exists()]
    assert not missing, f"{doc.relative_to(REPO)} links to missing files: {missing}"


def test_figure_gallery_shows_every_figure_it_lists():
    text = (REPO / "docs" / "figures.md").read_text()
    listed = set(re.findall(r"`(\w+\.png)`", text))
    shown = set(re.findall(r"!\[[^\]]*\]\(figures/(\w+\.png)\)", text))
    on_disk = {p.name for p in (REPO / "docs" / "figures").glob("*.png")}
    assert listed and listed <= shown, f"listed but not shown: {sorted(listed - shown)}"
    assert shown <= on_disk, f"shown but missing in docs/figures: {sorted(shown - on_disk)}"
    assert on_disk <= shown, f"in docs/figures but not shown: {sorted(on_disk - shown)}"
    assert "MODEL.md" not in text  # cite the paper or the shipped docs, which a user has
