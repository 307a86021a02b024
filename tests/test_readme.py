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


@pytest.mark.parametrize("page", ["README.md", "results/NOTES.md"])
def test_every_relative_link_resolves(page):
    path = ROOT / page
    targets = re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", path.read_text(encoding="utf-8"))
    local = [t for t in targets if not re.match(r"[a-z]+:", t)]
    assert local, f"{page} links nothing"
    missing = [t for t in local if not (path.parent / t).exists()]
    assert missing == [], f"{page} links to missing files"
