"""python -m jaxlander.sweep: sweeps by name or by path and the errors that tell them apart, the
help of each sweep, and the sweep files shipped with the package (found from any directory)."""

from __future__ import annotations

import os
import re
import subprocess
import textwrap
import tomllib
from pathlib import Path

import pytest
from tiny_sweeps import PY, REPO, TINY_EVAL, read_csv, write

from jaxlander.cli import sweep_cli as sweep
from jaxlander.sweep.config import load_sweep

# --- CLI ----------------------------------------------------------------------------------


@pytest.mark.slow
def test_unknown_sweep_exits_2_listing_names():
    r = subprocess.run(
        [PY, "-m", "jaxlander.sweep", "nosuch"],
        cwd=REPO,
        capture_output=True,
        text=True,
        env=dict(os.environ, PYTHONPATH=str(REPO)),
    )
    assert r.returncode == 2
    for name in sweep.SWEEP_NAMES:
        assert name in r.stderr


def test_help_lists_the_sweeps(capsys):
    with pytest.raises(SystemExit) as info:
        sweep.main(["--help"])
    assert info.value.code == 0
    out = capsys.readouterr().out
    for name in sweep.SWEEP_NAMES:
        assert name in out


@pytest.mark.slow
def test_a_sweep_file_path_is_accepted_and_bad_names_and_paths_are_told_apart(tmp_path, capsys):
    def error(*argv):
        with pytest.raises(SystemExit) as info:
            sweep.main(list(argv))
        assert info.value.code == 2
        return capsys.readouterr().err

    err = error("nosuch")
    assert (
        "unknown sweep 'nosuch'" in err
        and "path of a .toml sweep file" in err
        and "no file" not in err
    )
    err = error(str(tmp_path / "mine.toml"))
    assert (
        f"sweep file {tmp_path / 'mine.toml'} does not exist" in err and "unknown sweep" not in err
    )
    assert error(str(tmp_path)).count("is not a file") == 1
    bad_toml = write(tmp_path, "[base\n", "broken.toml")
    assert sweep.main([str(bad_toml), "--executor", "inline", "--no-progress"]) == 2
    assert f"{bad_toml}: not valid TOML" in capsys.readouterr().err
    out = tmp_path / "out"  # a file of one's own, by path (relative or absolute)
    mine = write(tmp_path, TINY_EVAL, "mine.toml")
    assert (
        sweep.main(
            [str(mine), "--out", str(out), "--executor", "inline", "--no-progress", "--seeds", "0"]
        )
        == 0
    )
    assert len(read_csv(out / "summary.csv")) == 2


def test_sweep_name_help_shows_its_grid_budgets_and_output_folder(capsys):
    from jaxlander.sweep.describe import _value

    spec = load_sweep(REPO / "sweeps" / "forces.toml")
    assert sweep.main(["forces", "--help"]) == 0
    out = capsys.readouterr().out
    full, quick = len(spec.cells((0,))), len(spec.cells((0,), quick=True))
    for needle in (
        f"forces: {sweep.SWEEP_HELP['forces']}",
        " ".join(spec.description.split()[:8]),
        f"grid: {full} cells (with --quick: {quick})",
        "env.force: " + ", ".join(spec.axes[0].labels),
        "with --quick: " + ", ".join(spec.quick_axes[0].labels),
        'except the cells matching: sarsa.gamma = 0.99, kind = "train"',
        "budgets and settings of every cell ([base]):",
        "with --quick (smoke-test budgets, [quick]):",
        *(f"  {k} = {_value(v)}\n" for k, v in {**spec.base, **spec.quick}.items()),
        *(f"{f['name']}.png" for f in spec.figures),
        "output: results/forces/ (with --quick: results/quick/forces/; --out DIR",
    ):
        assert needle in out, needle
    for axis in spec.axes:
        assert all(label in out for label in axis.labels)
    assert "--executor" not in out  # not the general help again
    assert sweep.main(["--seeds", "0,1", "discretization", "-h"]) == 0
    assert (
        '5x4y gamma 0.99 (variant)  sarsa.scheme = "5x4y", sarsa.gamma = 0.99'
        in capsys.readouterr().out
    )
    assert sweep.main(["paper", "--help"]) == 0
    out = capsys.readouterr().out
    names = (
        "discretization",
        "hidden",
        "forces",
        "noise",
        "failure",
        "combined",
        "sarsa-ablation",
        "dqn-ablation",
        "robust",
    )
    assert all(name in out for name in names)
    assert "REPORT.md" in out
    from jaxlander.sweep.describe import paper_cost

    n_cells, hours = paper_cost()
    assert f"A fresh run computes {n_cells} cells" in out and f"about {hours:.0f} hours" in out
    # shared cells are counted once: fewer than the grids' sum, more than robust's 57 alone
    grids = int(re.search(r"(\d+) cells in all", out).group(1))
    assert 57 < n_cells < grids and hours > 1


# --- shipped with the package -------------------------------------------------------------


def installed_or_source(cwd: Path) -> tuple[dict, Path]:
    """(env, package root) for a `python -m jaxlander.sweep` run from `cwd`: the installed
    package when this interpreter has a regular (non-editable) install of it, as CI does;
    otherwise this checkout, on PYTHONPATH (an editable install may point at another one)."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    probe = subprocess.run(
        [
            PY,
            "-c",
            "import jaxlander, pathlib; "
            "print(pathlib.Path(jaxlander.__file__).resolve().parents[1])",
        ],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
    )
    root = Path(probe.stdout.strip()) if probe.returncode == 0 else None
    if root is not None and not (root / "pyproject.toml").is_file():
        return env, root
    return dict(env, PYTHONPATH=str(REPO)), REPO


@pytest.mark.slow
def test_shipped_sweeps_are_found_by_name_from_another_directory(tmp_path):
    env, root = installed_or_source(tmp_path)
    code = textwrap.dedent("""
        import jaxlander
        from jaxlander.sweep.catalog import FILE_SWEEPS, SWEEPS_DIR, sweep_path
        from jaxlander.sweep.config import load_sweep
        for name in FILE_SWEEPS:
            assert load_sweep(sweep_path(name)).cells((0,), quick=True), name
        print(jaxlander.__file__, SWEEPS_DIR)
    """)
    r = subprocess.run(
        [PY, "-c", code], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300
    )
    assert r.returncode == 0, r.stderr
    module, sweeps_dir = r.stdout.split()
    assert Path(module).is_relative_to(root)
    expected = REPO / "sweeps" if root == REPO else root / "jaxlander" / "sweeps"
    assert Path(sweeps_dir) == expected
    r = subprocess.run(
        [PY, "-m", "jaxlander.sweep", "discretization", "--help"],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 0, r.stderr
    assert "5x4y" in r.stdout and "results/discretization/" in r.stdout


@pytest.mark.slow
@pytest.mark.parametrize("name", ["failure"])
def test_quick_shipped_sweep_smoke(tmp_path, name):
    """A shipped sweep's --quick variant end to end (both algorithms, vanilla and retrained), run
    by name from a directory outside the repository."""
    out = tmp_path / name
    env, _ = installed_or_source(tmp_path)  # from another directory, as after pip install
    r = subprocess.run(
        [
            PY,
            "-m",
            "jaxlander.sweep",
            name,
            "--quick",
            "--seeds",
            "0,1",
            "--out",
            str(out),
            "--no-progress",
        ],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        env=env,
        timeout=300,
    )
    assert r.returncode == 0, r.stderr
    rows = read_csv(out / "summary.csv")
    assert {(row["agent"], row["variant"]) for row in rows} == {
        (a, v) for a in ("sarsa", "dqn") for v in ("vanilla", "retrained")
    } | {("sarsa gamma 0.99 (variant)", "vanilla")}
    assert all(row["env.failure"] == "0.2" and row["mean"] for row in rows)
    assert (out / "fig-failure.png").is_file() and (out / "provenance.json").is_file()


def test_pyproject_ships_every_subpackage_and_the_sweep_files():
    """The sweep files' one source is sweeps/; the wheel gets them, and the ETA's cost model
    (cost_model.json), as jaxlander/sweeps/: every file of the folder is shipped."""
    tool = tomllib.loads((REPO / "pyproject.toml").read_text())["tool"]["setuptools"]
    on_disk = {
        ".".join(p.parent.relative_to(REPO).parts)
        for p in (REPO / "jaxlander").rglob("__init__.py")
    }
    data = {"jaxlander.sweeps": REPO / "sweeps"}
    data |= {f"jaxlander.sweeps.{d.name}": d for d in (REPO / "sweeps").iterdir() if d.is_dir()}
    assert set(tool["packages"]) == on_disk | set(data)
    assert tool["package-dir"] == {"jaxlander.sweeps": "sweeps"}
    for package, folder in data.items():
        globs = tool["package-data"][package]
        assert {p.name for g in globs for p in folder.glob(g)} == {
            p.name for p in folder.iterdir() if p.is_file()
        }
