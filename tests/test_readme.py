"""The README is the front page: its commands install the pinned versions and its links resolve."""

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _command(marker: str) -> str:
    lines = (ROOT / "README.md").read_text(encoding="utf-8").splitlines()
    at = lines.index(f"<!-- {marker} -->")
    assert lines[at + 1].startswith("```"), f"{marker}: a code fence must follow the marker"
    return lines[at + 2]


@pytest.mark.parametrize("marker", ["command 1", "command 2"])
def test_the_readme_commands_install_through_the_constraints_file(marker):
    assert "pip install -c constraints.txt " in _command(marker)


PAGES = ["README.md", "results/REPORT.md"] + sorted(
    str(p.relative_to(ROOT)) for p in (ROOT / "results").glob("*/README.md")
)


def _targets(text: str) -> list[str]:
    """Markdown links and images, and HTML <img src>: the local ones, without #anchors."""
    found = re.findall(r'\]\(([^)\s]+)(?:\s+"[^"]*")?\)', text) + re.findall(
        r'<img[^>]*\ssrc="([^"]+)"', text
    )
    return [
        t.split("#", 1)[0] for t in found if not re.match(r"[a-z]+:", t) and not t.startswith("#")
    ]


def test_the_link_finder_sees_links_and_images():
    text = (
        '[a](x/y.md) ![b](p.png "t") <img src="g.gif" width="3"> [c](https://e.org) [d](#s) '
        "[e](z.md#s)"
    )
    assert _targets(text) == ["x/y.md", "p.png", "z.md", "g.gif"]


@pytest.mark.parametrize("page", PAGES)
def test_every_relative_link_and_image_resolves(page):
    path = ROOT / page
    missing = [
        t for t in _targets(path.read_text(encoding="utf-8")) if not (path.parent / t).exists()
    ]
    assert missing == [], f"{page} links to missing files"


def test_the_readme_stays_a_front_page():
    assert len((ROOT / "README.md").read_text(encoding="utf-8")) <= 10_000
