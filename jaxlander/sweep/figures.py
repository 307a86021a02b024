"""A sweep file's [[figures]], drawn from its finished cells (sweep_outputs.py writes the rest).

  curves.png       learning curves of the train cells, mean over seeds with a 95% CI band
  FIGURE.png       each [[figures]] entry ("curves" or "scores"), with the paper's values from its
                   `paper` entries on the same axes; figures of a --quick run say so in their titles

One mark is one result. Each cell a figure draws has a spot of its own: (x, hue) on a scores
figure, (panel, hue or label) on a curves figure; a selection that puts two cells on one spot
is refused with the figure and the cells named (check_figures, run before anything trains and
again before drawing).
"""

from __future__ import annotations

from pathlib import Path

from jaxlander.analysis.train_outputs import read_returns
from jaxlander.sweep.sweep_outputs import cell_view, fmt

QUICK_TITLE = "\n(quick budget: not the paper's)"


def _matches(view: dict, where: dict) -> bool:
    from jaxlander.sweep.config import flatten

    def ok(have, want):
        if isinstance(want, list) and not isinstance(have, list):
            return have in want  # a list of allowed values
        return have == want

    return all(ok(view.get(k), v) for k, v in flatten(where).items())


def figure_cells(fig: dict, cells) -> list:
    """The cells a figure draws: those its `where` matches (a curves figure: train cells only)."""
    chosen = [c for c in cells if _matches(cell_view(c), fig.get("where", {}))]
    return [c for c in chosen if c.kind == "train"] if fig.get("type") == "curves" else chosen


def category(view: dict, key: str | list | None) -> str:
    """A cell's value of a figure key as drawn: a key's setting, or several keys' joined by
    " / "."""
    if not key:
        return ""
    if isinstance(key, list):
        return " / ".join(category(view, k) for k in key)
    return fmt(view.get(key, ""))


def spot(fig: dict, cell) -> tuple[str, str, str]:
    """Where a cell lands: (panel, x category, hue); a curves figure without a hue gives each
    cell label its own colour, a scores figure without an x puts each label at its own x."""
    view = cell_view(cell)
    hue = category(view, fig.get("hue"))
    if fig.get("type") != "curves":
        return "", category(view, fig.get("x")) if fig.get("x") else view["label"], hue
    return category(view, fig.get("panel")), "", hue or view["label"]


def _spot_words(fig: dict, at: tuple[str, str, str]) -> str:
    panel, x, hue = at
    if fig.get("type") != "curves":
        return f"x {x!r}" + (f", hue {hue!r}" if fig.get("hue") else "")
    return f"curve {hue!r}" + (f" of panel {panel!r}" if fig.get("panel") else "")


def check_marks(fig: dict, cells, where: str) -> None:
    """SweepConfigError naming the figure and the cells when two of them land on one spot."""
    from jaxlander.sweep.config import SweepConfigError

    on: dict[tuple, list] = {}
    for c in figure_cells(fig, cells):
        on.setdefault(spot(fig, c), []).append(c.label)
    for at, labels in on.items():
        if len(labels) > 1:
            raise SweepConfigError(
                f"{where} ({fig['name']}) draws {len(labels)} cells on one spot "
                f"({_spot_words(fig, at)}): {', '.join(repr(lb) for lb in labels)}; one mark must "
                "be one result: narrow its `where` or add a key to its `hue` that tells them apart"
            )


def figure_categories(fig: dict, cells) -> dict[str, list[str]]:
    """What a figure's `paper` entries and `labels` may name: its x categories, hues (a curves
    figure without a hue: its curves' labels) and panels, and the curve labels of its train cells
    (curves), in the order they are drawn."""
    at = [spot(fig, c) for c in cells]
    return {
        "x": list(dict.fromkeys(x for _, x, _ in at)),
        "hue": list(dict.fromkeys(h for _, _, h in at))
        if fig.get("hue") or fig.get("type") == "curves"
        else [],
        "panel": list(dict.fromkeys(p for p, _, _ in at)) if fig.get("panel") else [],
        "group": list(dict.fromkeys(c.label for c in cells if c.kind == "train")),
    }


def check_paper_names(spec, cells) -> None:
    """Every x category, hue and curve group a figure's `paper` entry names, and every value its
    `labels` words, is in that figure (for the full grid: --quick drops categories);
    SweepConfigError naming the entry if not."""
    from jaxlander.sweep.config import SweepConfigError

    for i, fig in enumerate(spec.figures):
        cats = figure_categories(fig, figure_cells(fig, cells))
        for j, entry in enumerate(fig.get("paper", [])):
            named = {
                "x": list(entry.get("values", {})),
                "hue": [entry["hue"]] if "hue" in entry else [],
                "group": [entry["group"]] if "group" in entry else [],
            }
            for what, names in named.items():
                missing = [n for n in names if n not in cats[what]]
                if missing:
                    key = "values" if what == "x" else what
                    raise SweepConfigError(
                        f"{spec.path}: figures[{i}] ({fig['name']}).paper[{j}].{key} names "
                        f"{missing}, not in the figure; it has {what} {cats[what]}"
                    )
        unknown = [
            k for k in fig.get("labels", {}) if k not in cats["x"] + cats["hue"] + cats["panel"]
        ]
        if unknown:
            raise SweepConfigError(
                f"{spec.path}: figures[{i}] ({fig['name']}).labels names {unknown}, not an x "
                f"category, hue or panel of the figure; it has x {cats['x']}, hue {cats['hue']}, "
                f"panel {cats['panel']}"
            )


def check_figures(spec, cells, *, quick: bool = False) -> None:
    """Before anything trains: one spot per cell in every figure; the names of the paper's
    entries and of `labels` too, unless --quick (which drops categories they name)."""
    for i, fig in enumerate(spec.figures):
        check_marks(fig, cells, f"{spec.path}: figures[{i}]")
    if not quick:
        check_paper_names(spec, cells)


def references(fig: dict) -> list:
    """A [[figures]] table's `paper` entries as plots.Reference objects."""
    from jaxlander.analysis.plots import Reference

    return [
        Reference(
            label=e["label"],
            y=None if "y" not in e else float(e["y"]),
            values={str(k): float(v) for k, v in e.get("values", {}).items()},
            hue=e.get("hue"),
            group=e.get("group"),
        )
        for e in fig.get("paper", [])
    ]


def curves_figure(
    path, cells, store, *, title: str, curve: str | None = None, refs=()
) -> Path | None:
    """Mean over seeds with a 95% CI band, one line per train cell."""
    from jaxlander.analysis.plots import compare_curves_figure

    groups = {}
    for c in cells:
        if c.kind != "train":
            continue
        returns = read_returns(store.path(c.hash))
        if returns:
            groups[c.label] = [returns[s] for s in sorted(returns)]
    if not groups:
        return None
    if curve is None:
        curve = (
            "blocks" if all(c.algorithm != "dqn" for c in cells if c.kind == "train") else "rolling"
        )
    compare_curves_figure(path, groups, curve=curve, title=title, references=refs)
    return Path(path)


def seed_curves_figure(path, fig: dict, cells, store, *, title: str, refs=()) -> Path | None:
    """Each seed of each train cell its own thin line (`seeds = true`), in panels, on env steps."""
    from jaxlander.analysis.seed_curves import SeedCurve, draw

    labels, curves = fig.get("labels", {}), []
    for c in cells:
        panel, _, hue = spot(fig, c)
        returns = read_returns(store.path(c.hash))
        steps = read_returns(store.path(c.hash), "env_steps") if fig.get("x") == "env_steps" else {}
        curves += [
            SeedCurve(
                panel=panel,
                hue=labels.get(hue, hue),
                group=c.label,
                seed=s,
                returns=returns[s],
                steps=steps.get(s),
            )
            for s in sorted(returns)
        ]
    if not curves:
        return None
    draw(
        path,
        curves,
        title=title,
        curve=fig.get("curve", "rolling"),
        ylim=fig.get("ylim"),
        references=refs,
        panel_titles={p: labels.get(p, p) for p in dict.fromkeys(c.panel for c in curves)},
        x_label="env steps per seed" if fig.get("x") == "env_steps" else "training episode",
    )
    return Path(path)


def scores_figure(path, fig: dict, cells, records, *, title: str, refs=()) -> Path:
    from jaxlander.analysis.plots import Bar
    from jaxlander.analysis.plots import scores_figure as draw

    cats = figure_categories(fig, cells)
    bars = []
    for c in cells:
        _, x, hue = spot(fig, c)
        r = records[c.hash]
        bars.append(
            Bar(
                x=x,
                hue=hue,
                mean=float(r["mean"]),
                low=_nan(r["ci_low"]),
                high=_nan(r["ci_high"]),
                seed_means=tuple(float(m) for m in r["seed_means"]),
            )
        )
    hue = fig.get("hue")
    draw(
        path,
        bars,
        title=title,
        xs=cats["x"],
        hues=cats["hue"] or [""],
        references=refs,
        hue_title=" / ".join(hue) if isinstance(hue, list) else hue,
        hue_labels=fig.get("labels", {}),
        x_labels=fig.get("labels", {}),
        ylim=fig.get("ylim"),
    )
    return Path(path)


def _nan(v):
    return float("nan") if v is None else float(v)


def write_figures(
    out: Path, spec, cells, records, store, *, quick: bool = False, note: str = ""
) -> list[Path]:
    """curves.png and every [[figures]] entry; under --quick every title says so, and `note`
    (e.g. that some cells are not run yet) ends every title."""
    suffix = (QUICK_TITLE if quick else "") + note
    written = []
    p = curves_figure(
        out / "curves.png", cells, store, title=f"{spec.name}: training curves{suffix}"
    )
    if p:
        written.append(p)
    for i, fig in enumerate(spec.figures):
        check_marks(fig, cells, f"{spec.path}: figures[{i}]")
        chosen = figure_cells(fig, cells)
        if not chosen:
            continue
        path = out / f"{fig['name']}.png"
        title = fig.get("title", fig["name"]) + suffix
        if fig["type"] == "curves" and fig.get("seeds"):
            p = seed_curves_figure(path, fig, chosen, store, title=title, refs=references(fig))
        elif fig["type"] == "curves":
            p = curves_figure(
                path, chosen, store, title=title, curve=fig.get("curve"), refs=references(fig)
            )
        else:
            p = scores_figure(path, fig, chosen, records, title=title, refs=references(fig))
        if p:
            written.append(p)
    return written
