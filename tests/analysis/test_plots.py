"""Figures: curve.png beside its greedy evaluations, short runs, labelled lines, legends clear of
the axes, and no matplotlib warnings. Each figure is caught before it is closed and inspected."""

import warnings

import numpy as np
import pytest

import jaxlander.analysis.plots as plots
import jaxlander.analysis.seed_curves as seed_curves
from jaxlander.agents.baselines import RandomAgent
from jaxlander.analysis.train_outputs import write_training_outputs
from jaxlander.env.rollout import Episodes
from jaxlander.train.eval_protocol import EvalResult
from jaxlander.train.result import SeedRun, TrainResult


@pytest.fixture
def figures(monkeypatch):
    """Every figure the plots module writes, kept for inspection."""
    kept = []
    real = plots.atomic_write_figure

    def keep(path, fig):
        kept.append(fig)
        return real(path, fig)

    monkeypatch.setattr(plots, "atomic_write_figure", keep)
    monkeypatch.setattr(seed_curves, "atomic_write_figure", keep)
    return kept


def legend_texts(ax) -> list[str]:
    legend = ax.get_legend()
    return [] if legend is None else [t.get_text() for t in legend.get_texts()]


def assert_legend_outside(fig, ax):
    fig.canvas.draw()
    assert ax.get_legend().get_window_extent().x0 >= ax.get_window_extent().x1


def episodes(returns) -> Episodes:
    n = len(returns)
    return Episodes(
        group=np.zeros(n, np.int64),
        env=np.zeros(n, np.int64),
        ret=np.asarray(returns, np.float64),
        length=np.full(n, 100, np.int64),
        truncated=np.zeros(n, bool),
        end_step=np.arange(1, n + 1, dtype=np.int64) * 100,
    )


def test_curve_png_shows_the_evaluations_with_cis_beside_the_training_mean(tmp_path, figures):
    """The quickstart's complaint: the training mean tops out near 140 while the greedy
    evaluations (and the final score) are over 200; both must be on the curve."""
    rng = np.random.default_rng(0)
    rets = np.concatenate([np.linspace(-200, 140, 400), np.full(50, 140.0)]) + rng.normal(0, 5, 450)
    during = (
        {
            "mean": 194.2,
            "ci_low": 179.8,
            "ci_high": 208.5,
            "episodes": 100,
            "env_steps": 190_000,
            "train_episodes": 413,
        },
        {
            "mean": 238.2,
            "ci_low": 226.8,
            "ci_high": 249.5,
            "episodes": 100,
            "env_steps": 200_000,
            "train_episodes": 424,
        },
    )
    run = SeedRun(seed=0, agent=RandomAgent(0), episodes=episodes(rets), evaluations=during)
    result = TrainResult(
        algorithm="dqn", config={}, env_options={}, runs=(run,), wall_time_s=1.0, env_steps=200_000
    )
    final = EvalResult(returns=np.full(10, 221.5) + np.arange(10), lengths=np.full(10, 300), seed=0)
    write_training_outputs(tmp_path, result, final_evals={0: final}, curve="rolling", name="dqn")
    fig = figures[-1]
    ax = fig.axes[0]
    texts = legend_texts(ax)
    assert "greedy evaluations during training (95% CI)" in texts
    assert "final greedy evaluation of the saved agent (95% CI)" in texts
    assert "solved (200)" in texts
    assert "training return: mean of previous 100 episodes (n=1 seed)" in texts
    bars = [
        c for c in ax.containers if c.get_label() == "greedy evaluations during training (95% CI)"
    ]
    x, y = bars[0].lines[0].get_data()
    assert list(x) == [413, 424] and list(y) == [194.2, 238.2]
    assert ax.get_ylim()[1] > 249.5  # the CIs are inside the axes
    in_errorbars = [line for c in ax.containers for line in (c.lines[0], *c.lines[1])]
    for line in ax.lines:  # every line has a legend entry (an errorbar's is its container's)
        assert line in in_errorbars or line.get_label() in texts
    assert_legend_outside(fig, ax)


@pytest.mark.parametrize(
    "n, block, note",
    [
        (30, 10, "means of 10-episode blocks: fewer than 100 episodes"),
        (7, 1, "each episode's return: fewer than 20 episodes"),
    ],
)
def test_short_sarsa_run_draws_what_there_is_and_says_so(tmp_path, figures, n, block, note):
    what = "return of each episode" if block == 1 else f"mean of {block}-episode blocks"
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # "No artists with labels" and any other warning fail
        plots.training_curve_figure(
            tmp_path / "c.png",
            [np.arange(n, dtype=float), -np.arange(n, dtype=float)],
            curve="blocks",
            title="sarsa",
        )
        plots.training_curve_figure(
            tmp_path / "e.png",
            [np.arange(n, dtype=float)],
            curve="blocks",
            title="sarsa",
            finals=[{"x": n, "mean": 1.0, "ci_low": 0.0, "ci_high": 2.0}],
        )
    ax = figures[-2].axes[0]
    curve = [line for line in ax.lines if line.get_label().startswith("training return")][0]
    x, _ = curve.get_data()
    assert len(x) == n // block and x[0] == block
    assert note in ax.get_title() and ax.get_ylabel() == what
    # beside greedy evaluations the y label is "return" and the curve's label says the smoothing
    ax = figures[-1].axes[0]
    assert ax.get_ylabel() == "return" and f"training return: {what} (n=1 seed)" in legend_texts(ax)


def test_a_full_block_run_keeps_the_papers_100_episode_blocks(tmp_path, figures):
    plots.training_curve_figure(tmp_path / "c.png", [np.zeros(250)], curve="blocks", title="sarsa")
    ax = figures[-1].axes[0]
    assert list(ax.lines[0].get_data()[0]) == [100, 200] and "\n" not in ax.get_title()


def test_no_finished_episode_says_why_and_warns_nothing(tmp_path, figures):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        plots.compare_curves_figure(
            tmp_path / "c.png", {"dqn": [np.array([])]}, curve="rolling", title="t", hline=None
        )
    ax = figures[-1].axes[0]
    assert "no training episode finished" in " ".join(t.get_text() for t in ax.texts)
    assert ax.get_legend() is None


def test_reference_lines_take_their_curves_colour_and_are_labelled(tmp_path, figures):
    refs = [
        plots.Reference(label="paper (authors' log): 128 units, 205", y=205, group="128"),
        plots.Reference(label="paper (abstract): 170+", y=170),
    ]
    groups = {"64": [np.zeros(150), np.ones(150)], "128": [np.zeros(150), np.ones(150)]}
    plots.compare_curves_figure(
        tmp_path / "c.png", groups, curve="rolling", title="t", references=refs
    )
    fig = figures[-1]
    ax = fig.axes[0]
    by_label = {line.get_label(): line for line in ax.lines}
    assert by_label["paper (authors' log): 128 units, 205"].get_ydata()[0] == 205
    assert (
        by_label["paper (authors' log): 128 units, 205"].get_color()
        == by_label["128 (n=2 seeds)"].get_color()
    )
    assert "shaded: 95% CI over seeds" in legend_texts(ax)
    assert_legend_outside(fig, ax)


def test_scores_figure_puts_the_papers_markers_on_the_hues_bars(tmp_path, figures):
    bars = [
        plots.Bar(x=x, hue=h, mean=m, low=m - 5, high=m + 5, seed_means=(m - 1, m + 1))
        for x, m in (("regular_00", 150.0), ("large", 20.0))
        for h in ("vanilla", "retrained")
    ]
    ref = plots.Reference(
        label="paper (authors' table)",
        values={"regular_00": 159, "large": 24, "medium": 85},
        hue="vanilla",
    )
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        plots.scores_figure(
            tmp_path / "s.png",
            bars,
            title="forces",
            xs=["regular_00", "large"],
            hues=["vanilla", "retrained"],
            hue_title="variant",
            references=[ref],
        )
    fig = figures[-1]
    ax = fig.axes[0]
    marks = [c for c in ax.collections if c.get_label() == "paper (authors' table)"][0]
    offsets = marks.get_offsets()
    vanilla_x = sorted(
        p.get_x() + p.get_width() / 2
        for p in ax.patches
        if p.get_facecolor() == ax.patches[0].get_facecolor()
    )
    assert sorted(offsets[:, 1].tolist()) == [24, 159]  # medium is not on these axes
    assert sorted(offsets[:, 0].tolist()) == pytest.approx(vanilla_x)
    texts = legend_texts(ax)
    assert texts[:2] == ["variant: vanilla", "variant: retrained"]
    assert {"each seed", "solved (200)", "paper (authors' table)"} <= set(texts)
    assert_legend_outside(fig, ax)


def test_scores_figure_refuses_two_bars_on_one_spot(tmp_path):
    bars = [
        plots.Bar(x="128,128", hue="", mean=m, low=np.nan, high=np.nan) for m in (-686.0, 234.9)
    ]
    with pytest.raises(
        ValueError, match=r"'hidden'.*\[\('128,128', ''\)\].*one bar must be one result"
    ):
        plots.scores_figure(tmp_path / "s.png", bars, title="hidden", xs=["128,128"], hues=[""])
    assert not (tmp_path / "s.png").exists()


def test_scores_figure_keeps_its_ylim_and_writes_what_lies_outside(tmp_path, figures):
    bars = [
        plots.Bar(
            x="128", hue="fast", mean=234.9, low=189.2, high=280.7, seed_means=(221.5, 227.3, 255.9)
        ),
        plots.Bar(
            x="128",
            hue="paper",
            mean=-686.0,
            low=-2728.2,
            high=1356.3,
            seed_means=(-1298.7, 248.2, -1007.4),
        ),
    ]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        plots.scores_figure(
            tmp_path / "s.png",
            bars,
            title="hidden",
            xs=["128"],
            hues=["fast", "paper"],
            hue_title="preset",
            hue_labels={"paper": "paper preset (the paper's DQN)"},
            ylim=(-400, 320),
        )
    ax = figures[-1].axes[0]
    assert ax.get_ylim() == (-400, 320) and "y axis clipped to [-400, 320]" in ax.get_title()
    (note,) = [t.get_text() for t in ax.texts]  # only the paper preset's bar leaves the axis
    assert note == "mean -686\nCI [-2728, 1356]\nseeds -1299, -1007"
    edge = [c for c in ax.collections if c.get_label().startswith("a seed off the axis")]
    texts = legend_texts(ax)
    assert texts[:2] == ["preset: fast", "paper preset (the paper's DQN)"]  # words where given
    assert "a seed off the axis (its score written beside it)" in texts
    offsets = np.concatenate(
        [
            np.asarray(c.get_offsets())
            for c in ax.collections
            if c.get_paths() and c.get_offsets()[:, 1].min() == -400
        ]
    )
    assert len(edge) == 1 and offsets.shape[0] == 2  # the two seeds below it, on the edge


def test_seed_curves_name_the_diverged_seed_and_put_the_papers_line_in_its_panel(tmp_path, figures):
    from jaxlander.analysis.seed_curves import SeedCurve, draw

    steps = np.arange(1, 301) * 1000  # env steps when each episode ended
    learns, falls = np.linspace(-200, 250, 300), np.linspace(-200, -1500, 300)
    curves = [
        SeedCurve(
            panel="fast",
            hue="128 units",
            group="128 / fast",
            seed=0,
            returns=learns[:150],
            steps=steps[:150],
        ),
        SeedCurve(
            panel="paper", hue="128 units", group="128 / paper", seed=0, returns=falls, steps=steps
        ),
        SeedCurve(
            panel="paper", hue="128 units", group="128 / paper", seed=1, returns=learns, steps=steps
        ),
    ]
    ref = plots.Reference(label="paper (authors' log): 128 units, 205", y=205, group="128 / paper")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        draw(
            tmp_path / "c.png",
            curves,
            title="hidden",
            ylim=(-400, 300),
            references=[ref],
            panel_titles={"fast": "fast preset", "paper": "paper preset"},
            x_label="env steps per seed",
        )
    fast, paper = figures[-1].axes
    assert (fast.get_title(), paper.get_title()) == ("fast preset", "paper preset")
    assert (
        paper.get_ylim() == (-400, 300)
        and "clipped to [-400, 300]" in figures[-1]._suptitle.get_text()
    )
    assert [ln.get_label() for ln in fast.lines if ln.get_label().startswith("paper")] == []
    line = next(ln for ln in paper.lines if ln.get_label().startswith("paper (authors' log)"))
    seeds = [ln for ln in paper.lines if ln.get_label().startswith("128 units")]
    assert line.get_color() == seeds[0].get_color() and len(seeds) == 2
    assert list(seeds[1].get_xdata()) == list(steps)  # env steps on x
    texts = legend_texts(paper)  # one legend, right of the last panel
    assert texts[0] == "128 units (each seed one line)"
    diverged = texts[1]
    # a straight fall of 1300/299 per episode: its first 100 average -415, its last 100 -1285; the
    # rolling mean over the first i+1 episodes, -200 - 2.17 i, passes -400 at episode 93
    # (94,000 steps)
    assert diverged == (
        "128 units, seed 0: diverged (first 100 episodes -415, last 100 -1285); "
        "below the axis from 94k env steps, down to -1285"
    )
    assert (
        len([c for c in paper.collections if np.asarray(c.get_offsets())[0, 1] == -400]) == 1
    )  # where it leaves
    assert seeds[0].get_linestyle() == "-." and seeds[1].get_linestyle() == "-"


def test_each_hue_keeps_a_colour_of_its_own_past_the_ten_colour_cycle():
    from matplotlib.colors import to_rgba

    from jaxlander.analysis.colors import hue_color

    assert [hue_color(j, 3) for j in range(3)] == ["C0", "C1", "C2"]
    twelve = {to_rgba(hue_color(j, 12)) for j in range(12)}
    assert len(twelve) == 12  # the default cycle would repeat C0 and C1
    with pytest.raises(ValueError, match="21 hues"):
        hue_color(0, 21)


def test_a_curves_figure_of_twelve_groups_draws_twelve_colours(tmp_path, figures):
    from matplotlib.colors import to_rgba

    groups = {f"g{i}": [np.full(150, float(i)), np.full(150, i + 1.0)] for i in range(12)}
    plots.compare_curves_figure(tmp_path / "c.png", groups, curve="rolling", title="t")
    lines = [ln for ln in figures[-1].axes[0].lines if ln.get_label().startswith("g")]
    assert len(lines) == 12
    assert len({to_rgba(ln.get_color()) for ln in lines}) == 12
