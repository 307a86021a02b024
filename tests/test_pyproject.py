"""Packaging metadata that pip and setuptools read."""

import json
import re
import tomllib
from pathlib import Path

PYPROJECT = Path(__file__).resolve().parents[1] / "pyproject.toml"
ROOT = PYPROJECT.parent
CONSTRAINTS = ROOT / "constraints.txt"


def test_license_is_an_spdx_expression_and_the_build_backend_reads_it():
    """The TOML-table form ({ text = "MIT" }) is deprecated (setuptools warns that builds with it
    stop working in 2027); the SPDX string needs setuptools >= 77."""
    data = tomllib.loads(PYPROJECT.read_text(encoding="utf-8"))
    assert data["project"]["license"] == "MIT"
    assert "setuptools>=77" in data["build-system"]["requires"]


# --- Pinned installs: constraints.txt names the versions behind the committed results ---


def _pins() -> dict[str, str]:
    pins = {}
    for line in CONSTRAINTS.read_text(encoding="utf-8").splitlines():
        line = line.split("#", 1)[0].strip()
        if line:
            name, _, version = line.partition("==")
            assert version, f"constraints.txt: {line!r} is not an exact pin (NAME==VERSION)"
            pins[re.sub(r"[-_.]+", "-", name).lower()] = version
    return pins


def test_every_dependency_of_the_project_is_pinned_exactly():
    data = tomllib.loads(PYPROJECT.read_text(encoding="utf-8"))
    wanted = list(data["project"]["dependencies"])
    for extra in ("test", "ray", "tensorboard"):
        wanted += data["project"]["optional-dependencies"][extra]
    pins = _pins()
    names = {
        re.sub(r"[-_.]+", "-", re.split(r"[<>=!~\[; ]", d, maxsplit=1)[0]).lower() for d in wanted
    }
    assert names - set(pins) == set(), "dependencies without a pin in constraints.txt"


def test_the_committed_results_were_produced_by_the_pinned_versions():
    """A pin that changes is a change to results: every provenance.json under results/ that records
    package versions must record the pinned ones (or the results must be regenerated)."""
    pins = _pins()
    recorded = 0
    for path in sorted((ROOT / "results").rglob("provenance.json")):
        packages = json.loads(path.read_text(encoding="utf-8")).get("packages") or {}
        for name, version in packages.items():
            assert pins.get(name.lower()) == version, (
                f"{path.relative_to(ROOT)} records {name} {version}, "
                f"constraints.txt pins {pins.get(name.lower())}"
            )
            recorded += 1
    assert recorded > 0  # the committed results do record their versions
