"""The README is a front page (issue 21, item 7): short, its package table lists every package of
the workspace, and no relative link in it or in docs/ points at a file that is not there."""
from __future__ import annotations

import glob
import os
import re

import pytest

from conftest import ROOT, SRC

README = os.path.join(ROOT, "README.md")
MAX_LINES = 200
DOCS = sorted(glob.glob(os.path.join(ROOT, "docs", "**", "*.md"), recursive=True))
LINK = re.compile(r"\[[^\]]*\]\(([^)\s]+)(?:\s+\"[^\"]*\")?\)")  # [text](target "title")
FENCE = re.compile(r"^(```|~~~).*?^\1", re.M | re.S)


def read(path: str) -> str:
    with open(path, encoding="utf-8") as f:
        return f.read()


def section(text: str, title: str) -> str:
    """The text under the level-2 heading `title`, up to the next level-2 heading."""
    m = re.search(rf"^## {re.escape(title)}\s*$(.*?)(?=^## |\Z)", text, re.M | re.S)
    assert m, f"README.md has no '## {title}' section"
    return m.group(1)


def test_the_readme_is_short():
    n = len(read(README).splitlines())
    assert n <= MAX_LINES, (f"README.md has {n} lines, at most {MAX_LINES}: move detail to docs/ and dated "
                            "investigations to docs/experiments/")


def test_the_package_table_names_every_package():
    layout = section(read(README), "Layout")
    listed = set()
    for line in layout.splitlines():
        if line.startswith("|"):
            first = line.strip("|").split("|")[0]
            listed.update(re.findall(r"`([A-Za-z0-9_]+)`", first))
    packages = sorted(p for p in os.listdir(SRC) if os.path.isfile(os.path.join(SRC, p, "package.xml")))
    missing = [p for p in packages if p not in listed]
    assert not missing, f"packages of catkin_ws/src missing from README.md's package table (## Layout): {missing}"
    unknown = sorted(listed - set(packages))
    assert not unknown, f"README.md's package table names packages catkin_ws/src does not have: {unknown}"


@pytest.mark.parametrize("path", [README] + DOCS, ids=lambda p: os.path.relpath(p, ROOT))
def test_every_relative_link_points_at_a_file(path):
    text = FENCE.sub("", read(path))  # a code block's brackets are no links
    broken = []
    for target in LINK.findall(text):
        if re.match(r"^[a-z][a-z0-9+.-]*:", target) or target.startswith("#"):
            continue  # http:, https:, mailto:, or an anchor in the same page
        file = target.split("#", 1)[0]
        if not os.path.exists(os.path.normpath(os.path.join(os.path.dirname(path), file))):
            broken.append(target)
    assert not broken, f"{os.path.relpath(path, ROOT)} links to files that do not exist: {broken}"
