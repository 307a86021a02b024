"""Sweep files: TOML validation and its errors, the shipped files and the cells they share, grids,
dotted keys and cell hashes. Nothing here trains: files are read and their cells resolved."""

from __future__ import annotations

import pytest
from tiny_sweeps import REPO, TINY, write

from jaxlander.cli import sweep_cli as sweep
from jaxlander.sweep.cells import resolve_cell
from jaxlander.sweep.config import SweepConfigError, load_sweep
from jaxlander.sweep.schema import SettingsError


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
    bad(
        tmp_path,
        '[base]\nalgorithm = "random"\nseed = 3\n',
        "seed",
        "kind, algorithm, label, seeds",
    )
    bad(tmp_path, '[base]\nalgorithm = "random"\nseeds = 3\n', "seeds must be", "got 3")
    bad(tmp_path, '[base]\nalgorithm = "random"\nseeds = [1, 1]\n', "distinct", "[1, 1]")


def test_a_row_that_names_its_seeds_keeps_them_and_its_source_shares_them(tmp_path):
    text = (
        '[base]\nalgorithm = "random"\nrandom.episodes = 2\n[grid]\nvariant = [\n'
        '  { label = "mine", seeds = [3, 4], kind = "evaluate", trained_in.noise = 0.1 },\n'
        '  { label = "default" },\n]\n'
    )
    mine, default = load_sweep(write(tmp_path, text, "s.toml")).cells((0, 1))
    assert mine.seeds == (3, 4) and mine.source.seeds == (3, 4)
    assert default.seeds == (0, 1)
    plain = load_sweep(write(tmp_path, text.replace("seeds = [3, 4], ", ""), "p.toml"))
    assert plain.cells((3, 4))[0].hash == mine.hash  # the same cell as --seeds 3,4 gives
    assert plain.cells((0, 1))[0].hash != mine.hash


def test_a_controller_is_a_train_cell_only(tmp_path):
    text = '[base]\nalgorithm = "heuristic"\nkind = "evaluate"\n'
    bad(tmp_path, text, "algorithm 'heuristic' learns nothing", "kind = 'train'")
    (cell,) = load_sweep(write(tmp_path, '[base]\nalgorithm = "heuristic"\n', "h.toml")).cells((5,))
    assert cell.kind == "train" and cell.settings["config"] == {} and cell.eval_cost > cell.cost / 2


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


# --- the shipped sweep files --------------------------------------------------------------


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
            # forces and failure also evaluate the labelled gamma 0.99 variant's clean table
            with_variant = name in ("forces", "failure")
            assert sources == ({sarsa, variant, dqn} if with_variant else {sarsa, dqn}), name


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


def test_grid_ids_are_one_per_value_distinct_and_kept_out_of_the_label(tmp_path):
    grid = '[base]\nalgorithm = "random"\n[grid]\nagent = [\n  {one},\n  {two},\n]\n'

    def text(one, two):
        return grid.replace("{one}", one).replace("{two}", two)

    spec = load_sweep(
        write(
            tmp_path,
            text(
                '{ id = "a-1", label = "A one" }', '{ id = "b", label = "B", random.episodes = 2 }'
            ),
            "ok.toml",
        )
    )
    first, second = spec.cells((0,))
    assert first.label == "A one" and first.point == {"agent": "A one", "agent_id": "a-1"}
    assert second.point["agent_id"] == "b"
    bad(tmp_path, text('{ id = "a", label = "A" }', '{ label = "B" }'), "every value needs an id")
    bad(tmp_path, text('{ id = "A B", label = "A" }', '{ id = "b" }'), "lowercase", "'A B'")
    bad(tmp_path, text('{ id = "a", label = "A" }', '{ id = "a", label = "B" }'), "ids must differ")
