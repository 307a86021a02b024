"""Sweep figures: the paper's values from [[figures.paper]] on the same axes, validated when the
file is read; one mark per result (two cells on one spot are refused); --quick titles say so.
Tiny real cells (Sarsa 4 episodes, the random agent)."""

from pathlib import Path

import numpy as np
import pytest
from tiny_sweeps import TINY_GRID, write

import jaxlander.analysis.plots as plots
from jaxlander.cli import sweep_cli as sweep
from jaxlander.sweep.config import SweepConfigError, load_sweep
from jaxlander.sweep.figures import QUICK_TITLE, check_figures, check_paper_names, figure_cells

REPO = Path(__file__).resolve().parents[2]

TINY = (
    TINY_GRID
    + """
[[figures]]
name = "scores"
title = "tiny scores"
type = "scores"
x = "agent"
hue = "env.failure"

[[figures.paper]]
label = "paper (authors' table)"
hue = "0.2"
values = { sarsa = 150, random = -170 }

[[figures.paper]]
label = "paper: 100+"
y = 100

[[figures]]
name = "tiny-curves"
title = "tiny curves"
type = "curves"
where = { "env.failure" = 0.0 }

[[figures.paper]]
label = "paper (abstract): 170+"
y = 170
group = "sarsa / 0.0"
"""
)


@pytest.fixture
def figures(monkeypatch):
    kept = {}
    real = plots.atomic_write_figure

    def keep(path, fig):
        kept[Path(path).stem] = fig
        return real(path, fig)

    monkeypatch.setattr(plots, "atomic_write_figure", keep)
    return kept


def legend_texts(ax) -> list[str]:
    return [t.get_text() for t in ax.get_legend().get_texts()]


@pytest.mark.slow
def test_papers_values_are_drawn_on_the_sweeps_figures_and_quick_titles_say_so(tmp_path, figures):
    path, out = write(tmp_path, TINY), tmp_path / "out"
    args = [str(path), "--out", str(out), "--executor", "inline", "--seeds", "0,1", "--no-progress"]
    assert sweep.main(args) == 0
    ax = figures["scores"].axes[0]
    assert (
        ax.get_title() == "tiny scores"
        and QUICK_TITLE not in figures["tiny-curves"].axes[0].get_title()
    )
    texts = legend_texts(ax)
    assert {
        "paper (authors' table)",
        "paper: 100+",
        "solved (200)",
        "each seed",
        "env.failure: 0",
        "env.failure: 0.2",
    } <= set(texts)
    marks = next(c for c in ax.collections if c.get_label() == "paper (authors' table)")
    assert sorted(marks.get_offsets()[:, 1].tolist()) == [-170, 150]
    line = next(ln for ln in ax.lines if ln.get_label() == "paper: 100+")
    assert list(line.get_ydata()) == [100, 100]
    cax = figures["tiny-curves"].axes[0]
    ref = next(ln for ln in cax.lines if ln.get_label() == "paper (abstract): 170+")
    curve = next(ln for ln in cax.lines if ln.get_label().startswith("sarsa / 0.0 (n=2"))
    assert ref.get_color() == curve.get_color()
    # the same cells under --quick (this file has no [quick] table: they are reused)
    assert sweep.main(args + ["--quick"]) == 0
    for name in ("scores", "tiny-curves", "curves"):
        assert QUICK_TITLE in figures[name].axes[0].get_title()


def bad(tmp_path, figure_text: str, *needles):
    text = TINY.split("[[figures]]")[0] + figure_text
    with pytest.raises(SweepConfigError) as info:
        load_sweep(write(tmp_path, text, "bad.toml"))
    for needle in needles:
        assert needle in str(info.value), str(info.value)


def test_bad_paper_entries_are_refused_with_the_entry_named(tmp_path):
    head = '[[figures]]\nname = "s"\ntype = "scores"\nx = "agent"\n[[figures.paper]]\n'
    bad(tmp_path, head + "y = 100\n", "figures[0].paper[0]", "label")
    bad(tmp_path, head + 'label = "p"\n', "exactly one of y", "values")
    bad(tmp_path, head + 'label = "p"\ny = 1\nvalues = { sarsa = 2 }\n', "exactly one of y")
    bad(tmp_path, head + 'label = "p"\ny = "high"\n', "paper[0].y must be a number")
    bad(tmp_path, head + 'label = "p"\nvalues = { sarsa = "high" }\n', "values must map", "sarsa")
    bad(
        tmp_path,
        head + 'label = "p"\ny = 1\ncolour = "red"\n',
        "unknown key 'colour'",
        "label, y, values",
    )
    bad(tmp_path, head + 'label = "p"\ny = 1\ngroup = "sarsa"\n', "group is for curves figures")
    curves = '[[figures]]\nname = "c"\ntype = "curves"\n[[figures.paper]]\n'
    bad(tmp_path, curves + 'label = "p"\nvalues = { sarsa = 2 }\n', "reference lines (y, group)")


def test_paper_names_must_be_in_the_figure_except_under_quick(tmp_path):
    text = TINY.replace(
        "values = { sarsa = 150, random = -170 }", "values = { sarsa = 150, naive = 1 }"
    )
    spec = load_sweep(write(tmp_path, text))
    with pytest.raises(
        SweepConfigError, match=r"paper\[0\]\.values names \['naive'\].*\['sarsa', 'random'\]"
    ):
        check_paper_names(spec, spec.cells((0,)))
    spec = load_sweep(write(tmp_path, TINY.replace('group = "sarsa / 0.0"', 'group = "dqn"')))
    with pytest.raises(SweepConfigError, match=r"paper\[0\]\.group names \['dqn'\]"):
        check_paper_names(spec, spec.cells((0,)))
    out = tmp_path / "out"  # the CLI refuses it before anything trains
    assert (
        sweep.main(
            [
                str(write(tmp_path, text, "cli.toml")),
                "--out",
                str(out),
                "--executor",
                "inline",
                "--no-progress",
            ]
        )
        == 2
    )
    assert not out.exists()


SHIPPED = [n for n in sweep.SWEEP_NAMES if n != "paper"]


@pytest.mark.parametrize("name", SHIPPED)
def test_every_shipped_figure_of_a_paper_figure_draws_the_papers_values(name):
    spec = load_sweep(REPO / "sweeps" / f"{name}.toml")
    cells = spec.cells((0, 1, 2))
    check_figures(spec, cells)  # every category named is in the full grid; one spot per cell
    check_figures(spec, spec.cells((0,), quick=True), quick=True)
    for fig in spec.figures:
        if "(paper Fig" in fig.get("title", ""):
            assert fig.get("paper"), (
                f"{name}: {fig['name']} reproduces a paper figure without its values"
            )
        for entry in fig.get("paper", []):
            assert entry["label"].startswith("paper"), entry


def test_the_authors_force_table_and_rolling_means_are_in_the_sweep_files():
    forces = {f["name"]: f for f in load_sweep(REPO / "sweeps" / "forces.toml").figures}
    (table,) = forces["fig-force-sarsa"]["paper"]
    assert table["values"] == {
        "regular_00": 159,
        "regular_01": 162,
        "regular_10": 170,
        "regular_11": 171,
        "medium": 85,
        "large": 24,
    }
    # on the faithful table's vanilla bars, not the gamma 0.99 variant's
    assert table["hue"] == "sarsa / vanilla" and "authors' table" in table["label"]
    hidden = {f["name"]: f for f in load_sweep(REPO / "sweeps" / "hidden.toml").figures}
    lines = {e["group"]: e["y"] for e in hidden["fig-dqn-hidden"]["paper"]}
    assert lines == {"64,64 / paper": 178, "128,128 / paper": 205, "256,256 / paper": 190}
    disc = {f["name"]: f for f in load_sweep(REPO / "sweeps" / "discretization.toml").figures}
    assert {e.get("y") for e in disc["fig-sarsa-discretization"]["paper"]} == {170}
    assert any(e.get("values") == {"5x4y": 161} for e in disc["scores"]["paper"])
    failure = load_sweep(REPO / "sweeps" / "failure.toml").figures
    assert all(any(e.get("y") == 100 for e in f["paper"]) for f in failure)


def test_quick_figures_of_a_shipped_sweep_keep_only_the_categories_they_have(tmp_path, figures):
    """forces --quick has two of the six regimes: the table's markers for those two only."""
    from jaxlander.sweep.figures import references, scores_figure

    spec = load_sweep(REPO / "sweeps" / "forces.toml")
    fig = next(f for f in spec.figures if f["name"] == "fig-force-sarsa")
    chosen = figure_cells(fig, spec.cells((0,), quick=True))
    records = {
        c.hash: {"mean": 0.0, "ci_low": None, "ci_high": None, "seed_means": [0.0]} for c in chosen
    }
    scores_figure(tmp_path / "f.png", fig, chosen, records, title="t", refs=references(fig))
    ax = figures["f"].axes[0]
    marks = next(c for c in ax.collections if c.get_label().startswith("paper (authors' table)"))
    assert sorted(np.asarray(marks.get_offsets())[:, 1].tolist()) == [24, 159]
    # three bars per regime, the faithful vanilla ones first; the authors' stars sit on those
    assert len(ax.patches) == 6
    faithful = sorted(
        b.get_x() + b.get_width() / 2
        for b in ax.patches
        if b.get_facecolor() == ax.patches[0].get_facecolor()
    )
    assert sorted(np.asarray(marks.get_offsets())[:, 0].tolist()) == pytest.approx(faithful)
    texts = legend_texts(ax)
    assert texts[:3] == [
        "faithful table (gamma 0.95), trained clean",
        "faithful table (gamma 0.95), retrained under the force",
        "gamma 0.99 table (labelled variant), trained clean",
    ]
    assert not any(t.startswith("agent / variant:") for t in texts)


SPOT = (
    TINY_GRID
    + """
[[figures]]
name = "two-on-one"
type = "scores"
x = "env.failure"
"""
)


def test_two_cells_on_one_spot_are_refused_with_the_figure_and_cells_named(tmp_path):
    spec = load_sweep(path := write(tmp_path, SPOT))
    for quick in (False, True):
        with pytest.raises(SweepConfigError) as info:
            check_figures(spec, spec.cells((0,), quick=quick), quick=quick)
        message = str(info.value)
        assert (
            "figures[0] (two-on-one) draws 2 cells on one spot (x '0'): "
            "'sarsa / 0.0', 'random / 0.0'" in message
        )
        assert "one mark must be one result" in message
    out = tmp_path / "out"  # the CLI refuses it before anything trains, under --quick too
    assert (
        sweep.main(
            [str(path), "--out", str(out), "--executor", "inline", "--quick", "--no-progress"]
        )
        == 2
    )
    assert not out.exists()
    # a hue of one key or of several (joined " / ") tells them apart: side by side, one bar each
    for hue in ('"agent"', '["agent", "env.failure"]'):
        spec = load_sweep(write(tmp_path, SPOT + f"hue = {hue}\n", "ok.toml"))
        check_figures(spec, spec.cells((0,)))


def test_two_train_cells_on_one_curve_are_refused(tmp_path):
    text = (
        TINY_GRID.replace("[base]\n", '[base]\nlabel = "same"\n')
        + """
[[figures]]
name = "one-curve"
type = "curves"
where = { algorithm = "sarsa" }
"""
    )
    spec = load_sweep(write(tmp_path, text))
    with pytest.raises(
        SweepConfigError, match=r"\(one-curve\) draws 2 cells on one spot \(curve 'same'\)"
    ):
        check_figures(spec, spec.cells((0,)))


def test_figure_shape_keys_are_checked_when_the_file_is_read(tmp_path):
    curves = '[[figures]]\nname = "c"\ntype = "curves"\n'
    bad(
        tmp_path,
        curves + 'panel = "agent"\n',
        "figures[0] (c): panel of a curves figure",
        "set seeds = true",
    )
    bad(
        tmp_path,
        curves + 'seeds = true\nx = "agent"\n',
        "x of a curves figure must be one of ['episode', 'env_steps']",
    )
    scores = '[[figures]]\nname = "s"\ntype = "scores"\nx = "agent"\n'
    bad(tmp_path, scores + "seeds = true\n", "seeds is for curves figures only")
    bad(tmp_path, scores + "ylim = [300, -400]\n", "ylim must be [low, high] with low < high")
    bad(tmp_path, scores + "hue = []\n", "hue must be a key or a non-empty array of keys")
    bad(tmp_path, scores + "hue = 3\n", "hue must be str or list, got 3")
    spec = load_sweep(
        write(tmp_path, TINY.split("[[figures]]")[0] + scores + 'labels = { sarsaa = "Sarsa" }\n')
    )
    with pytest.raises(
        SweepConfigError, match=r"labels names \['sarsaa'\], not an x category, hue or panel"
    ):
        check_paper_names(spec, spec.cells((0,)))


def test_labels_word_the_x_categories_of_a_scores_figure(tmp_path, figures):
    """`labels` may name an x category: its tick reads as the words, the data keep the name."""
    import matplotlib

    matplotlib.use("Agg")
    bars = [
        plots.Bar(x="sarsa", hue="", mean=1.0, low=0.0, high=2.0, seed_means=(1.0,)),
        plots.Bar(x="dqn", hue="", mean=2.0, low=1.0, high=3.0, seed_means=(2.0,)),
    ]
    plots.scores_figure(
        tmp_path / "s.png",
        bars,
        title="t",
        xs=["sarsa", "dqn"],
        hues=[""],
        x_labels={"sarsa": "faithful table (gamma 0.95)"},
    )
    ax = figures["s"].axes[0]
    assert [t.get_text() for t in ax.get_xticklabels()] == ["faithful table (gamma 0.95)", "dqn"]


def test_shipped_hidden_size_figures_split_the_presets(tmp_path):
    """hidden: the scores give each preset its own bar; the curves one panel per preset, on env
    steps, each seed its own line, the paper's lines in the paper preset's panel only."""
    hidden = {f["name"]: f for f in load_sweep(REPO / "sweeps" / "hidden.toml").figures}
    assert hidden["scores"]["hue"] == "preset" and hidden["scores"]["ylim"]
    curves = hidden["fig-dqn-hidden"]
    assert (curves["panel"], curves["hue"], curves["x"], curves["seeds"]) == (
        "preset",
        "dqn.hidden",
        "env_steps",
        True,
    )
    assert all(e["group"].endswith(" / paper") for e in curves["paper"])
