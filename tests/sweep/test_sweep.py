"""The sweep module: TOML validation, grids, hashing, the cell store, resume, executors, CLI.

Budgets are tiny (a few episodes) but every cell really trains and evaluates.
"""

from __future__ import annotations

import csv
import json
import os
import shutil
import signal
import subprocess
import sys
import textwrap
import time
import tomllib
from pathlib import Path

import pytest
from tiny_sweeps import TINY_GRID, write

from jaxlander.provenance import recorded_path
from jaxlander.sweep import cli as sweep
from jaxlander.sweep.catalog import FILE_SWEEPS
from jaxlander.sweep.cells import resolve_cell
from jaxlander.sweep.config import SweepConfigError, load_sweep
from jaxlander.sweep.executors import LocalExecutor, worker_core
from jaxlander.sweep.schedule import collect_jobs, run_jobs
from jaxlander.sweep.schema import SettingsError
from jaxlander.sweep.store import CellStore

REPO = Path(__file__).resolve().parents[2]
PY = sys.executable

# Real but tiny: Sarsa 4 episodes per seed, the random agent, 4 greedy evaluation episodes.
TINY = (
    'description = "tiny"\n'
    + TINY_GRID
    + """
[[figures]]
name = "scores"
type = "scores"
x = "agent"
hue = "env.failure"
"""
)

# An evaluate cell (vanilla: trained clean, evaluated under failure) next to its train cells.
TINY_EVAL = """
[base]
algorithm = "sarsa"
sarsa.scheme = "1x1y"
sarsa.episodes = 3
eval.episodes = 3
eval.num_envs = 3
env.failure = 0.2
[grid]
variant = [{ label = "vanilla", kind = "evaluate" }, { label = "retrained", kind = "train" }]
"""


def bad(tmp_path, text, *needles):
    path = write(tmp_path, text, "bad.toml")
    with pytest.raises(SweepConfigError) as info:
        load_sweep(path).cells((0,))
    msg = str(info.value)
    assert str(path) in msg
    for needle in needles:
        assert needle in msg, msg
    return msg


# --- validation ---------------------------------------------------------------------------


def test_unknown_key_names_file_key_and_allowed(tmp_path):
    bad(
        tmp_path,
        '[base]\nalgorithm = "sarsa"\nsarsa.alphaa = 0.3\n',
        "sarsa.alphaa",
        "alpha",
        "episodes",
    )
    bad(tmp_path, 'colour = 1\n[base]\nalgorithm = "random"\n', "colour", "base, grid")
    bad(tmp_path, '[base]\nalgorithm = "random"\nenvv.noise = 0.1\n', "envv", "env, trained_in")
    bad(
        tmp_path,
        '[base]\nalgorithm = "random"\nenv.nois = 0.1\n',
        "env.nois",
        "noise",
        "failure",
        "force",
    )
    bad(tmp_path, '[base]\nalgorithm = "random"\nseeds = 3\n', "seeds", "kind, algorithm, label")


def test_wrong_types_and_bad_values_rejected(tmp_path):
    bad(
        tmp_path,
        '[base]\nalgorithm = "sarsa"\nsarsa.episodes = "many"\n',
        "sarsa.episodes",
        "integer",
    )
    bad(tmp_path, '[base]\nalgorithm = "sarsa"\nsarsa.alpha = 2.0\n', "alpha", "(0, 1]")
    bad(tmp_path, '[base]\nalgorithm = "sarsa"\nsarsa.scheme = "9x9y"\n', "9x9y", "5x4y")
    bad(
        tmp_path,
        '[base]\nalgorithm = "random"\nenv.force = "gale"\n',
        "gale",
        "regular_00",
        "large",
    )
    bad(tmp_path, '[base]\nalgorithm = "random"\nenv.failure = 1.5\n', "failure", "[0, 1]")
    bad(tmp_path, '[base]\nalgorithm = "genetic"\n', "genetic", "sarsa", "dqn", "random")
    bad(tmp_path, '[base]\nalgorithm = "dqn"\ndqn.hidden = [64, "x"]\n', "dqn.hidden[1]", "integer")
    bad(tmp_path, '[base]\nalgorithm = "dqn"\ndqn.preset = "slow"\n', "dqn.preset", "fast", "paper")
    bad(
        tmp_path,
        '[base]\nalgorithm = "sarsa"\nagent.policy = "psychic"\n',
        "policy",
        "greedy",
        "pomdp",
    )
    bad(
        tmp_path,
        '[base]\nalgorithm = "random"\n[grid]\n"env.noise" = [0.1, { a = 1 }]\n',
        "env.noise",
        "mixes",
    )
    bad(
        tmp_path,
        '[base]\nalgorithm = "random"\n[grid]\n"env.noise" = [0.1]\n[quick.grid]\nx = [1]\n',
        "[quick.grid] x",
        "env.noise",
    )
    bad(tmp_path, '[base\nalgorithm = "random"\n', "not valid TOML")


def test_bad_file_stops_before_anything_trains(tmp_path, capsys):
    path = write(
        tmp_path,
        TINY.replace('"env.failure" = [0.0, 0.2]', '"env.failure" = [0.0, 2.0]'),
        "bad.toml",
    )
    out = tmp_path / "out"
    assert sweep.main([str(path), "--out", str(out), "--executor", "inline", "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert str(path) in err and "failure" in err
    assert not out.exists()


def test_every_shipped_sweep_file_validates():
    for name in (n for n in sweep.SWEEP_NAMES if n != "paper"):
        spec = load_sweep(REPO / "sweeps" / f"{name}.toml")
        full, quick = spec.cells((0, 1, 2)), spec.cells((0, 1, 2), quick=True)
        assert full and quick
        assert all(c.settings["eval"]["episodes"] == 100 for c in full)  # the protocol


def test_vanilla_sources_are_the_clean_cells_of_discretization_and_hidden():
    """One clean Sarsa 5x4y and one clean DQN 128 serve every sweep (computed once in `paper`)."""
    for quick in (False, True):

        def cells(name):
            return load_sweep(REPO / "sweeps" / f"{name}.toml").cells((0, 1, 2), quick=quick)

        by_agent = {c.point["agent"]: c.hash for c in cells("discretization")}
        sarsa, variant = by_agent["5x4y"], by_agent["5x4y gamma 0.99 (variant)"]
        dqn = next(c.hash for c in cells("hidden") if c.point["dqn.hidden"] == "128,128")
        for name in ("forces", "noise", "failure", "combined"):
            sources = {c.source.hash for c in cells(name) if c.source is not None}
            # forces also evaluates the labelled gamma 0.99 variant's clean table
            assert sources == ({sarsa, variant, dqn} if name == "forces" else {sarsa, dqn}), name


# --- grids and hashing --------------------------------------------------------------------


def test_grid_product_dotted_keys_labels_and_exclude(tmp_path):
    spec = load_sweep(write(tmp_path, TINY))
    cells = spec.cells((0, 1))
    assert len(cells) == 4
    assert [c.point for c in cells] == [
        {"agent": a, "env.failure": f} for a in ("sarsa", "random") for f in ("0.0", "0.2")
    ]
    assert (
        cells[1].settings["env"]["failure"] == 0.2 and cells[1].settings["config"]["episodes"] == 4
    )
    assert cells[0].settings["config"]["scheme"] == "1x1y"  # the inline table's dotted key
    excluded = TINY.replace(
        'description = "tiny"',
        'description = "tiny"\nexclude = [{ algorithm = "random", env.failure = 0.2 }]',
    )
    assert len(load_sweep(write(tmp_path, excluded, "ex.toml")).cells((0,))) == 3


def test_nested_and_quoted_dotted_keys_are_the_same_setting():
    a = resolve_cell({"algorithm": "random", "random.episodes": 7, "env.noise": 0.05}, (0, 1))
    b = resolve_cell(
        {"algorithm": "random", "random.episodes": 7, "env.noise": 0.05, "label": "other"}, (0, 1)
    )
    c = resolve_cell(
        {"algorithm": "random", "random.episodes": 7, "env.noise": 0.05, "env.failure": 0.0}, (0, 1)
    )
    assert a.hash == b.hash == c.hash  # labels and explicit defaults do not change the cell


def test_cell_hash_is_stable_and_covers_seeds_and_settings():
    cell = resolve_cell({"algorithm": "random", "random.episodes": 7}, (0, 1))
    assert (
        cell.hash == "598a4f597cb15d7e"
    )  # changing this orphans every stored result: bump HASH_VERSION
    assert resolve_cell({"algorithm": "random", "random.episodes": 7}, (0, 2)).hash != cell.hash
    assert resolve_cell({"algorithm": "random", "random.episodes": 8}, (0, 1)).hash != cell.hash
    ev = resolve_cell(
        {"algorithm": "random", "random.episodes": 7, "kind": "evaluate", "env.failure": 0.2},
        (0, 1),
    )
    assert ev.source.hash == cell.hash and ev.hash != cell.hash


def test_backend_is_a_trainer_option_hashed_only_when_it_changes_numbers():
    base = {"algorithm": "sarsa", "sarsa.episodes": 5}
    plain = resolve_cell(base, (0,))
    assert plain.settings["train_options"]["backend"] == "auto"
    for same in ("gymnasium", "lean", "lean_mp"):  # bit-identical backends share the cells
        assert resolve_cell({**base, "sarsa.backend": same}, (0,)).hash == plain.hash
    assert resolve_cell({**base, "sarsa.backend": "envpool"}, (0,)).hash != plain.hash
    with pytest.raises(SettingsError, match=r"sarsa\.backend must be one of .*'lean'.*got 'fast'"):
        resolve_cell({**base, "sarsa.backend": "fast"}, (0,))


# --- store, resume, executors -------------------------------------------------------------


def run_spec(text, tmp_path, name="tiny.toml", seeds=(0, 1), **kw):
    spec = load_sweep(write(tmp_path, text, name))
    cells = spec.cells(seeds)
    store = CellStore(tmp_path / name.replace(".toml", "") / "cells")
    stats = run_jobs(collect_jobs([(store, cells)]), progress=False, log=lambda m: None, **kw)
    return cells, store, stats


def scores(store, cells):
    return {
        c.hash: (store.record(c.hash)["seed_means"], store.record(c.hash)["per_seed"])
        for c in cells
    }


def test_resume_skips_finished_cells_and_rerun_recomputes(tmp_path):
    cells, store, stats = run_spec(TINY_EVAL, tmp_path, executor="inline")
    assert stats.computed == 3  # the retrained cell, the clean source and the vanilla evaluation
    first = scores(store, cells)
    for _, per_seed in first.values():  # each seed's agent on its own eval seed, as `train` does
        assert {s: e["eval_seed"] for s, e in per_seed.items()} == {"0": 0, "1": 1}
    for c in cells:
        files = {p.name for p in store.path(c.hash).rglob("*") if p.is_file()}
        assert {"cell.json", "evals.csv"} <= files
        if c.kind == "train":
            assert {"returns.csv", "seed0.npz", "seed1.npz"} <= files
    _, _, again = run_spec(TINY_EVAL, tmp_path, executor="inline")
    assert (again.computed, again.reused) == (0, 3)
    _, _, redo = run_spec(TINY_EVAL, tmp_path, executor="inline", rerun=True)
    assert redo.computed == 3
    assert scores(store, cells) == first  # deterministic


def test_local_pool_and_ray_give_identical_results(tmp_path):
    """The Ray side runs as users run it, `--executor ray` in a process of its own. Starting a
    local Ray from this process instead (where earlier tests have started JAX) forks a
    multithreaded process (Ray's Popen with a preexec_fn), the cause of JAX's os.fork warning."""
    pytest.importorskip("ray")
    cells, local, _ = run_spec(TINY_EVAL, tmp_path / "b", executor="local", workers=2)
    r = subprocess.run(
        [
            PY,
            "-m",
            "jaxlander.sweep",
            str(write(tmp_path, TINY_EVAL)),
            "--executor",
            "ray",
            "--workers",
            "2",
            "--seeds",
            "0,1",
            "--out",
            str(tmp_path / "c"),
            "--no-progress",
        ],
        cwd=REPO,
        env=dict(os.environ, PYTHONPATH=str(REPO)),
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert r.returncode == 0, r.stderr
    assert "os.fork()" not in r.stderr
    remote = CellStore(tmp_path / "c" / "cells")
    assert scores(local, cells) == scores(remote, cells)
    for c in cells:
        assert local.files(c.hash)["evals.csv"] == remote.files(c.hash)["evals.csv"]


def _affinity_after(seconds: float) -> tuple[int, list[int]]:
    time.sleep(seconds)  # long enough that each worker takes one task
    return os.getpid(), sorted(os.sched_getaffinity(0))


def test_worker_core_policy():
    assert [worker_core(i, 2, [0, 1]) for i in range(2)] == [0, 1]
    assert (
        worker_core(0, 1, [3, 5]) is None
    )  # one worker: two one-worker sweeps must not share a core
    assert worker_core(0, 3, [0, 1]) is None  # more workers than cores: leave them to the OS


@pytest.mark.skipif(
    not hasattr(os, "sched_getaffinity") or len(os.sched_getaffinity(0)) < 2,
    reason="needs Linux affinity and 2 cores",
)
def test_local_pool_pins_each_worker_to_a_core_of_its_own(monkeypatch):
    monkeypatch.delenv("JAXLANDER_PIN", raising=False)
    ex = LocalExecutor(2)
    try:
        got = dict(f.result() for f in [ex.pool.submit(_affinity_after, 1.0) for _ in range(2)])
    finally:
        ex.shutdown()
    assert all(len(cores) == 1 for cores in got.values()), got
    assert len(got) == 2 and len({cores[0] for cores in got.values()}) == 2, got


def read_csv(path: Path) -> list[dict]:
    with path.open(newline="") as f:
        return list(csv.DictReader(f))


# --- CLI ----------------------------------------------------------------------------------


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


def test_cli_writes_summary_figures_and_provenance(tmp_path):
    out = tmp_path / "out"
    assert (
        sweep.main(
            [
                str(write(tmp_path, TINY)),
                "--out",
                str(out),
                "--executor",
                "inline",
                "--seeds",
                "0,1",
                "--no-progress",
            ]
        )
        == 0
    )
    rows = read_csv(out / "summary.csv")
    assert len(rows) == 4
    for col in (
        "label",
        "hash",
        "kind",
        "algorithm",
        "agent",
        "env.failure",
        "seeds",
        "mean",
        "ci_low",
        "ci_high",
        "score_seed0",
        "score_seed1",
    ):
        assert col in rows[0], col
    for row in rows:
        per_seed = [float(row["score_seed0"]), float(row["score_seed1"])]
        assert float(row["mean"]) == pytest.approx(sum(per_seed) / 2, abs=1e-3)
        assert float(row["ci_low"]) <= float(row["mean"]) <= float(row["ci_high"])
    assert (out / "curves.png").stat().st_size > 0 and (out / "scores.png").stat().st_size > 0
    prov = json.loads((out / "provenance.json").read_text())
    for key in ("command", "git_revision", "seeds", "packages", "machine", "wall_time_s"):
        assert key in prov
    assert prov["seeds"] == [0, 1] and prov["cells_computed"] == 4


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


def test_cells_finished_before_the_package_moved_are_reused_after_it(tmp_path):
    """results/sarsa-full was computed at b347fc7, when the modules were flat (jaxlander/sweep.py,
    sarsa_train.py, ...): the same settings still hash to the same cells, and the scheduler copies
    them instead of training again."""
    cells = load_sweep(REPO / "sweeps" / "sarsa-full.toml").cells((0, 1, 2))
    committed = CellStore(REPO / "results" / "sarsa-full" / "cells")
    assert all(committed.done(c.hash) and committed.record(c.hash)["hash"] == c.hash for c in cells)
    jobs = collect_jobs([(CellStore(tmp_path / "cells"), cells[:2])])
    stats = run_jobs(jobs, executor="inline", cache=[committed], progress=False)
    assert stats.computed == 0 and stats.reused == len(jobs) >= 2
    assert all(CellStore(tmp_path / "cells").done(h) for h in jobs)


# --- shipped with the package (issue 14, item 4) ------------------------------------------


def installed_or_source(cwd: Path) -> tuple[dict, Path]:
    """(env, package root) for a `python -m jaxlander.sweep` run from `cwd`: the installed
    package when this interpreter has a regular (non-editable) install of it, as CI does;
    otherwise this checkout, on PYTHONPATH (an editable install may point at another one)."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    probe = subprocess.run(
        [
            PY,
            "-c",
            "import jaxlander, pathlib; print(pathlib.Path(jaxlander.__file__).resolve().parents[1])",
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


def test_pyproject_ships_every_subpackage_and_the_sweep_files():
    """The sweep files' one source is sweeps/; the wheel gets them as jaxlander/sweeps/."""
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
            p.name for p in folder.glob("*.toml")
        }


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


# --- results on disk: provenance, reuse, locks, workers (items 7-10) ----------------------


def strict_json(path: Path):
    def refuse(name):
        raise ValueError(f"{path} is not JSON: {name}")

    return json.loads(path.read_text(), parse_constant=refuse)


def run_cli(tmp_path, out, *extra, seeds="0"):
    return sweep.main(
        [
            str(write(tmp_path, TINY_EVAL)),
            "--out",
            str(out),
            "--executor",
            "inline",
            "--no-progress",
            "--seeds",
            seeds,
            *extra,
        ]
    )


def test_a_run_that_computes_nothing_leaves_the_provenance_as_it_was(tmp_path):
    """Reading the results must not dirty a checkout: the history belongs to runs that produce."""
    out = tmp_path / "out"
    assert run_cli(tmp_path, out) == 0
    before = {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()}
    assert run_cli(tmp_path, out) == 0  # computes nothing
    assert {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()} == before


def test_a_rerun_keeps_the_earlier_runs_provenance(tmp_path):
    out = tmp_path / "out"
    assert run_cli(tmp_path, out) == 0
    first = strict_json(out / "provenance.json")
    assert first["cells_computed"] == 2 and len(first["runs"]) == 1
    for h, origin in first["cell_origins"].items():
        assert (origin["origin"], origin["run"]) == ("computed", 0)
        assert (
            origin["provenance"]["git_revision"] == first["git_revision"]
            and origin["wall_time_s"] > 0
        )
    assert run_cli(tmp_path, out, "--rerun") == 0  # computes both cells again
    prov = strict_json(out / "provenance.json")
    assert prov["runs"][0] == first["runs"][0]  # the first run, with its command and timings
    assert (prov["runs"][1]["cells_computed"], prov["runs"][1]["cells_reused"]) == (2, 0)
    assert prov["cells_computed"] == 2  # the top level is the latest run
    assert {(o["origin"], o["run"]) for o in prov["cell_origins"].values()} == {("computed", 1)}
    for cell in (out / "cells").iterdir():
        strict_json(cell / "cell.json")  # one seed: an undefined CI is null


def test_a_provenance_file_from_before_run_histories_is_kept_as_the_first_run(tmp_path):
    from jaxlander.sweep.outputs import earlier_runs

    # results/discretization/provenance.json was such a file until its paper-budget run; its
    # history now starts with that legacy run (57 cells computed at f6ee5e9).
    committed = json.loads((REPO / "results" / "discretization" / "provenance.json").read_text())
    assert earlier_runs(committed)[0]["cells_computed"] == 57
    out = tmp_path / "out"
    assert run_cli(tmp_path, out) == 0
    grid = list(strict_json(out / "provenance.json")["cell_origins"])
    legacy = {
        "command": "python jaxlander/sweep.py paper --rerun",
        "git_revision": "f6ee5e9",
        "cells": 2,
        "cells_computed": 57,
        "cells_reused": 0,
        "wall_time_s": 1764.9,
        "seeds": [0],
        "cell_wall_time_s": {h: 91.0 for h in grid},
    }
    (out / "provenance.json").write_text(json.dumps(legacy))
    assert run_cli(tmp_path, out) == 0
    prov = strict_json(out / "provenance.json")
    assert prov["runs"][0] == legacy and len(prov["runs"]) == 2
    assert {(o["origin"], o["run"]) for o in prov["cell_origins"].values()} == {("computed", 0)}


def test_the_report_names_the_runs_that_computed_the_cells_not_a_rerun():
    from jaxlander.sweep.outputs import provenance_digest

    prov = {
        "command": "rerun",
        "git_revision": "b",
        "wall_time_s": 2.0,
        "runs": [
            {"command": "first", "git_revision": "a", "wall_time_s": 100.0, "cells_computed": 3},
            {"command": "rerun", "git_revision": "b", "wall_time_s": 2.0, "cells_computed": 0},
        ],
        "cell_origins": {"h": {"provenance": {"git_revision": "a"}}},
    }
    digest = provenance_digest(prov)
    assert (digest["command"], digest["git_revision"], digest["wall_time_s"]) == (
        "first",
        "a",
        100.0,
    )


def test_cells_are_reused_only_from_the_projects_sweep_folders_and_the_log_says_from_where(
    tmp_path, capsys
):
    assert run_cli(tmp_path, tmp_path / "b") == 0  # a folder of one's own beside --out
    capsys.readouterr()
    assert run_cli(tmp_path, tmp_path / "a") == 0
    err = capsys.readouterr().err
    assert "= 3 cells: 3 to compute, 0 reused" in err and str(tmp_path / "b") not in err
    shutil.copytree(tmp_path / "b", tmp_path / "failure")  # a shipped sweep's folder beside --out
    assert run_cli(tmp_path, tmp_path / "c") == 0
    err = capsys.readouterr().err
    source = tmp_path / "failure" / "cells"
    assert (
        "= 3 cells: 0 to compute, 3 reused" in err
        and f"reusing finished cells from {source}" in err
    )
    assert err.count(f") from {source}") == 3
    origins = strict_json(tmp_path / "c" / "provenance.json")["cell_origins"].values()
    # provenance.json names the store as a result does (relative to the repository, else <outside>/NAME)
    assert {(o["origin"], o.get("from")) for o in origins} == {("reused", recorded_path(source))}


def test_project_stores_are_the_shipped_sweeps_folders_only(tmp_path):
    from jaxlander.sweep.store import project_stores

    for name in ("forces", "hidden", "b", "mine"):
        (tmp_path / name / "cells").mkdir(parents=True)
    found = project_stores(tmp_path, FILE_SWEEPS, exclude=[tmp_path / "hidden" / "cells"])
    assert [s.root for s in found] == [tmp_path / "forces" / "cells"]


def sweep_process(tmp_path, out, *extra) -> subprocess.Popen:
    """A real sweep (2 pool workers, slow enough to be caught running)."""
    path = write(tmp_path, TINY.replace("sarsa.episodes = 4", "sarsa.episodes = 8"), "slow.toml")
    return subprocess.Popen(
        [
            PY,
            "-m",
            "jaxlander.sweep",
            str(path),
            "--workers",
            "2",
            "--no-progress",
            "--seeds",
            "0,1",
            "--out",
            str(out),
            *extra,
        ],
        cwd=REPO,
        env=dict(os.environ, PYTHONPATH=str(REPO)),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )


def wait_for(condition, timeout=180.0, what="condition"):
    deadline = time.time() + timeout
    while time.time() < deadline:
        if condition():
            return
        time.sleep(0.05)
    raise AssertionError(f"timed out waiting for {what}")


def test_a_second_sweep_on_a_busy_folder_exits_2_naming_the_first_and_takes_over_its_lock_once_killed(
    tmp_path, capsys
):
    out = tmp_path / "out"
    first = sweep_process(tmp_path, out)
    lock = out / ".sweep.lock"
    try:
        wait_for(lambda: lock.is_file() and lock.read_text().strip(), what="the first sweep's lock")
        assert run_cli(tmp_path, out) == 2
        err = capsys.readouterr().err
        assert f"another sweep is writing {out} (pid {first.pid}: " in err and "slow.toml" in err
        assert json.loads(lock.read_text())["pid"] == first.pid  # untouched
    finally:
        first.kill()  # SIGKILL: the lock file stays behind
        first.wait()
    assert lock.is_file()
    assert run_cli(tmp_path, out) == 0
    err = capsys.readouterr().err
    assert (
        f"taking over the stale lock {lock} left by a sweep that is no longer running (pid {first.pid}"
        in err
    )
    assert not lock.exists()  # released


def _proc_stat(pid: int) -> list[str] | None:
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return None


def _alive(pid: int) -> bool:
    stat = _proc_stat(pid)
    return stat is not None and stat[0] not in ("Z", "X")


def _pool_workers(parent: int) -> list[int]:
    found = []
    for p in Path("/proc").iterdir():
        if p.name.isdigit() and (stat := _proc_stat(int(p.name))) and int(stat[1]) == parent:
            try:
                if b"spawn_main" in (p / "cmdline").read_bytes():
                    found.append(int(p.name))
            except OSError:
                pass
    return found


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="reads /proc (Linux)")
def test_pool_workers_exit_within_seconds_when_their_sweep_is_killed(tmp_path):
    out = tmp_path / "out"
    proc = sweep_process(tmp_path, out)
    workers = []
    try:
        wait_for(lambda: any((out / "cells").glob("*/cell.json")), what="a first finished cell")
        workers = _pool_workers(proc.pid)
        assert len(workers) == 2
        os.kill(proc.pid, signal.SIGKILL)  # the driver only: nothing can stop its pool for it
        proc.wait()
        wait_for(
            lambda: not any(_alive(w) for w in workers), timeout=10.0, what="the workers to exit"
        )
    finally:
        proc.kill()
        proc.wait()
        for w in workers:
            if _alive(w):
                os.kill(w, signal.SIGKILL)


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="reads /proc (Linux)")
def test_a_worker_without_pdeathsig_exits_by_its_watchdog_when_its_parent_dies(tmp_path):
    """The fallback where PR_SET_PDEATHSIG is not there (or not armed): a thread polling the
    parent's pid."""
    ready = tmp_path / "ready"
    script = write(
        tmp_path,
        textwrap.dedent(f"""
        import multiprocessing, os, sys, time
        from jaxlander.sweep.executors import die_with_parent

        def child(parent):
            die_with_parent(parent, pdeathsig=False, interval_s=0.2)
            open({str(ready)!r}, "w").close()
            time.sleep(120)

        if __name__ == "__main__":
            p = multiprocessing.get_context("spawn").Process(target=child, args=(os.getpid(),))
            p.start()
            print(p.pid, flush=True)
            time.sleep(120)
    """),
        "parent.py",
    )
    parent = subprocess.Popen(
        [PY, str(script)],
        stdout=subprocess.PIPE,
        text=True,
        env=dict(os.environ, PYTHONPATH=str(REPO)),
    )
    child = int(parent.stdout.readline())
    try:
        wait_for(ready.is_file, timeout=60.0, what="the child's watchdog")
        parent.kill()
        parent.wait()
        wait_for(lambda: not _alive(child), timeout=5.0, what="the child to exit")
    finally:
        parent.kill()
        parent.wait()
        if _alive(child):
            os.kill(child, signal.SIGKILL)


# --- counts and the repository (items 12, 14) ---------------------------------------------


def test_one_count_grid_plus_sources_equals_computed_plus_reused_with_episodes_apart(
    tmp_path, capsys
):
    out = tmp_path / "out"
    assert run_cli(tmp_path, out, seeds="0,1") == 0
    err = capsys.readouterr().err
    assert (
        "2 cells in the grid + 1 source cell whose trained agents the grid evaluates = 3 cells: "
        "3 to compute, 0 reused"
    ) in err
    assert "tiny: 2 grid cells ->" in err and "3 cells: 3 computed, 0 reused" in err
    done = [line for line in err.splitlines() if line.startswith("done ")]
    assert len(done) == 3
    assert sum("trained 3 episodes per seed, evaluated 3 per seed" in line for line in done) == 2
    assert (
        sum(
            "no training (evaluates trained agents), evaluated 3 episodes per seed" in line
            for line in done
        )
        == 1
    )
    assert [line.rsplit("[", 1)[1].split(" cells")[0] for line in done] == ["1/3", "2/3", "3/3"]
    assert run_cli(tmp_path, out, seeds="0,1") == 0
    err = capsys.readouterr().err
    assert "= 3 cells: 0 to compute, 3 reused" in err and f"3 already in {out / 'cells'}" in err
    assert "3 cells: 0 computed, 3 reused" in err


def test_episode_counts_say_training_and_evaluation_apart():
    from jaxlander.sweep.schedule import episodes_text

    dqn = {
        "kind": "train",
        "seeds": [0, 1, 2],
        "train_episodes": 3100,
        "train_episodes_per_seed": [1000, 1000, 1100],
        "eval_episodes": 300,
    }
    assert episodes_text(dqn) == "trained 1000-1100 episodes per seed, evaluated 100 per seed"
    old = {
        "kind": "train",
        "seeds": [0, 1, 2],
        "train_episodes": 60,
        "eval_episodes": 30,
    }  # before per-seed counts
    assert episodes_text(old) == "trained 20 episodes per seed, evaluated 10 per seed"


def test_quick_outputs_and_the_readme_gif_are_git_ignored():
    if not (REPO / ".git").exists():
        pytest.skip("not a git checkout")
    r = subprocess.run(
        ["git", "check-ignore", "-v", "results/quick/forces/summary.csv", "landing.gif"],
        cwd=REPO,
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0 and len(r.stdout.splitlines()) == 2, r.stdout + r.stderr
    tracked = subprocess.run(["git", "check-ignore", "-q", "results/forces/summary.csv"], cwd=REPO)
    assert tracked.returncode == 1  # real results stay committed


def test_outputs_only_writes_what_is_finished_and_says_what_is_missing(tmp_path):
    """--outputs-only computes nothing: with one of the four cells removed after a full run, it
    writes the three finished rows, records one missing cell, leaves the cell store alone and
    exits 2 (one cell could not be used)."""
    path = write(tmp_path, TINY)
    out = tmp_path / "out"
    args = [str(path), "--out", str(out), "--seeds", "0", "--executor", "inline", "--no-progress"]
    assert sweep.main(args) == 0
    cells = load_sweep(path).cells((0,))
    gone = next(c for c in cells if c.algorithm == "random")
    import shutil

    shutil.rmtree(out / "cells" / gone.hash)
    assert sweep.main(args + ["--outputs-only"]) == 2
    assert not (out / "cells" / gone.hash).exists()  # nothing computed
    rows = list(csv.DictReader(open(out / "summary.csv")))
    assert len(rows) == len(cells) - 1 and gone.hash not in {r["hash"] for r in rows}
    prov = json.loads((out / "provenance.json").read_text())
    assert prov["cells"] == len(cells) - 1 and prov["cells_missing"] == 1


def test_each_ablation_shares_its_faithful_cell_with_the_sweep_it_explains():
    """The faithful cell of an ablation is the same cell (same hash) as the one in the sweep whose
    result it explains, so `paper` computes it once and the pair compares like with like."""
    from jaxlander.sweep.catalog import sweep_path
    from jaxlander.sweep.config import load_sweep

    def cells(name):
        return {c.label: c.hash for c in load_sweep(sweep_path(name)).cells((0, 1, 2))}

    hidden, dqn = cells("hidden"), cells("dqn-ablation")
    assert dqn["faithful"] == hidden["128,128 / paper"]
    assert dqn["target network"] not in hidden.values()
    discretization, sarsa = cells("discretization"), cells("sarsa-ablation")
    assert sarsa["5x4y / faithful"] == discretization["5x4y"]
