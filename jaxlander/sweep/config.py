"""Sweep files: sweeps/NAME.toml, read with the standard library's tomllib.

  description = "..."
  [base]            settings every cell starts from (dotted keys: sarsa.alpha = 0.3); the env's
                    condition is env.noise / env.failure / env.force / env.wind, or a condition
                    drawn per episode, env.mixture = [{weight = 2, force = "large"},
                    {noise = [0, 0.1], failure = [0, 0.3]}] (jaxlander.env.mixture)
  [grid]            axes; the cells are their product. An axis is either a setting key with a
                    list of values ("sarsa.scheme" = ["5x4y", "naive"]) or a free name with a
                    list of tables of settings (agent = [{algorithm = "sarsa"}, ...]); a
                    table's `label` names that value in figures and summary.csv
  exclude = [...]   tables of settings; a cell matching every key of one is dropped
  [quick]           settings applied last under --quick (small budgets for smoke tests);
  [quick.grid]      replaces the values of some [grid] axes under --quick
  [[figures]]       figures this sweep reproduces (sweep/figures.py): name, type ("curves" or
                    "scores"), title, where (the cells drawn), x (scores: the setting on x;
                    curves: "episode" or "env_steps"), hue (a key or an array of keys: one
                    colour per value), labels (the words an x, hue or panel value is shown as:
                    { vanilla = "trained clean" }), ylim ([low, high]: what lies outside is
                    named, not drawn), curves only: curve, panel (one axes per value of a key),
                    seeds (true: each seed its own thin line); and the paper's own values to draw
                    on the same axes, one [[figures.paper]] table each:
                      label = "paper (authors' table)"   the legend entry (required)
                      y = 170                            a reference line, or
                      values = { regular_00 = 159 }      markers at x categories (scores only)
                      hue = "vanilla"                    the bars the markers sit on (scores)
                      group = "5x4y"                     the curve whose colour it takes (curves)
                    Without --quick, every x category, hue, group and label named must be in the
                    figure, and under any budget each cell drawn must have a spot of its own: two
                    cells on one (x, hue) of a scores figure, or on one curve, are refused
                    (sweep.figures.check_figures, run before anything trains).

Every cell is resolved (all its config objects built) when the file is loaded, so a bad key,
type or value stops the sweep before anything trains, with the file and key in the message.
"""

from __future__ import annotations

import itertools
import tomllib
from dataclasses import dataclass
from pathlib import Path

from jaxlander.sweep.cells import CellSpec, resolve_cell
from jaxlander.sweep.schema import SettingsError

TOP_LEVEL = ("description", "base", "grid", "exclude", "quick", "figures")
FIGURE_KEYS = {
    "name": str,
    "type": str,
    "title": str,
    "where": dict,
    "x": str,
    "hue": (str, list),
    "labels": dict,
    "ylim": list,
    "curve": str,
    "panel": str,
    "seeds": bool,
    "paper": list,
}
FIGURE_TYPES = ("curves", "scores")
CURVES_ONLY = ("curve", "panel", "seeds")
CURVES_X = ("episode", "env_steps")
PAPER_KEYS = {"label": str, "y": (int, float), "values": dict, "hue": str, "group": str}


class SweepConfigError(ValueError):
    """A sweep file that cannot be run; the message starts with the file."""


ID_SUFFIX = "_id"  # a grid point's `<axis>_id`: the stable id of its value on that axis
ID_CHARS = frozenset("abcdefghijklmnopqrstuvwxyz0123456789._-")


@dataclass(frozen=True)
class Axis:
    name: str
    values: tuple[dict, ...]  # flat settings overrides, one per value
    labels: tuple[str, ...]  # what tables and figures show (free to change)
    is_table: bool
    ids: tuple[str, ...] = ()  # what code looks a value up by (never changes); () when none


@dataclass(frozen=True)
class SweepSpec:
    name: str
    path: Path
    description: str
    base: dict
    axes: tuple[Axis, ...]
    exclude: tuple[dict, ...]
    quick: dict
    figures: tuple[dict, ...]
    quick_axes: tuple[Axis, ...] = ()  # [quick.grid]: axes replaced under --quick

    def axes_for(self, *, quick: bool = False) -> tuple[Axis, ...]:
        """The grid's axes, with the [quick.grid] replacements under --quick."""
        replaced = {a.name: a for a in self.quick_axes} if quick else {}
        return tuple(replaced.get(a.name, a) for a in self.axes)

    def points(self, *, quick: bool = False):
        """(flat settings, grid point) of every cell, unresolved (cheap: nothing is imported)."""
        axes = self.axes_for(quick=quick)
        for combo in itertools.product(*(range(len(a.values)) for a in axes)):
            flat = dict(self.base)
            point, ids = {}, {}
            for axis, i in zip(axes, combo):
                flat.update(axis.values[i])
                point[axis.name] = axis.labels[i]
                if axis.ids:
                    ids[axis.name + ID_SUFFIX] = axis.ids[i]
            if any(excludes(ex, flat, point) for ex in self.exclude):
                continue
            if quick:
                flat.update(self.quick)
            label = " / ".join(point.values()) if point else None
            if label and "label" not in self.base:
                flat["label"] = label
            yield flat, {**point, **ids}

    def check_exclude(self) -> None:
        """Each exclude entry drops at least one point of the full grid: one that drops none
        (a misspelt key or value) would silently keep cells the file means to leave out."""
        axes = self.axes_for()
        for i, ex in enumerate(self.exclude):
            for combo in itertools.product(*(range(len(a.values)) for a in axes)):
                flat, point = dict(self.base), {}
                for axis, j in zip(axes, combo):
                    flat.update(axis.values[j])
                    point[axis.name] = axis.labels[j]
                if excludes(ex, flat, point):
                    break
            else:
                raise SweepConfigError(
                    f"{self.path}: exclude[{i}] {ex} matches no cell of the grid; its keys are "
                    "settings (e.g. kind, sarsa.gamma) or axis names "
                    f"({', '.join(a.name for a in axes)}) with one of that axis's labels"
                )

    def cells(self, seeds, *, quick: bool = False) -> list[CellSpec]:
        """Every cell of the grid, resolved; SweepConfigError naming the file and cell if bad."""
        self.check_exclude()
        cells = []
        for flat, point in self.points(quick=quick):
            try:
                cells.append(resolve_cell(flat, seeds, point))
            except SettingsError as exc:
                where = f" (grid point {point})" if point else ""
                raise SweepConfigError(f"{self.path}{where}: {exc}") from exc
        hashes = [c.hash for c in cells]
        if len(set(hashes)) != len(hashes):
            raise SweepConfigError(f"{self.path}: two grid points give the same cell; check [grid]")
        return cells


_MISSING = object()


def excludes(entry: dict, flat: dict, point: dict) -> bool:
    """An exclude entry matches a grid point when each of its keys does: by the point's setting
    of that key, or for an axis name, by the point's label on that axis."""
    return all(flat.get(k, _MISSING) == v or point.get(k, _MISSING) == v for k, v in entry.items())


def flatten(table: dict, prefix: str = "") -> dict:
    """Nested tables -> dotted keys; arrays (and tables inside arrays) are leaves."""
    flat = {}
    for key, value in table.items():
        full = f"{prefix}{key}"
        if isinstance(value, dict):
            flat.update(flatten(value, f"{full}."))
        else:
            flat[full] = value
    return flat


def _value_label(value) -> str:
    return ",".join(map(str, value)) if isinstance(value, list) else str(value)


def _axis(path, name: str, values) -> Axis:
    if not isinstance(values, list) or not values:
        raise SweepConfigError(
            f"{path}: [grid] {name} must be a non-empty array of values or of tables, got "
            f"{values!r}"
        )
    tables = [isinstance(v, dict) for v in values]
    if any(tables) and not all(tables):
        raise SweepConfigError(
            f"{path}: [grid] {name} mixes tables and plain values; use one or the other"
        )
    if all(tables):
        overrides = tuple(flatten(v) for v in values)
        ids = _ids(path, name, [o.pop("id", None) for o in overrides])
        labels = tuple(str(o.pop("label", None) or _table_label(o)) for o in overrides)
        return Axis(name, overrides, labels, True, ids)
    return Axis(
        name, tuple({name: v} for v in values), tuple(_value_label(v) for v in values), False
    )


def _ids(path, name: str, ids: list) -> tuple[str, ...]:
    """An axis's ids: none, or one per value, distinct, of lowercase letters, digits and ._-."""
    if all(i is None for i in ids):
        return ()
    for i in ids:
        if not isinstance(i, str) or not i or not set(i) <= ID_CHARS:
            raise SweepConfigError(
                f"{path}: [grid] {name}: every value needs an id of lowercase letters, digits "
                f"and ._- once one has (claims look cells up by it), got {i!r}"
            )
    if len(set(ids)) != len(ids):
        raise SweepConfigError(f"{path}: [grid] {name}: ids must differ, got {ids}")
    return tuple(ids)


def _table_label(flat: dict) -> str:
    return ", ".join(f"{k}={_value_label(v)}" for k, v in flat.items())


def _check_keys(where: str, table: dict, allowed: dict, numbers: tuple[str, ...] = ()) -> None:
    """Each key of a [[figures]] table is one of `allowed` and holds a value of its type(s); a key
    in `numbers` holds an int or a float (not a bool)."""
    for key, value in table.items():
        if key not in allowed:
            raise SweepConfigError(f"{where}: unknown key {key!r}; allowed: {', '.join(allowed)}")
        if key in numbers and not _is_number(value):
            raise SweepConfigError(f"{where}.{key} must be a number, got {value!r}")
        kinds = allowed[key] if isinstance(allowed[key], tuple) else (allowed[key],)
        if key not in numbers and not isinstance(value, kinds):
            raise SweepConfigError(
                f"{where}.{key} must be {' or '.join(k.__name__ for k in kinds)}, got {value!r}"
            )


def _check_figures(path, figures) -> tuple[dict, ...]:
    if not isinstance(figures, list):
        raise SweepConfigError(f"{path}: figures must be an array of tables ([[figures]])")
    for i, fig in enumerate(figures):
        if not isinstance(fig, dict):
            raise SweepConfigError(f"{path}: figures[{i}] must be a table")
        _check_keys(f"{path}: figures[{i}]", fig, FIGURE_KEYS)
        if fig.get("type") not in FIGURE_TYPES or "name" not in fig:
            raise SweepConfigError(
                f"{path}: figures[{i}] needs name and type (one of {list(FIGURE_TYPES)})"
            )
        _check_figure_shape(f"{path}: figures[{i}] ({fig['name']})", fig)
        for j, entry in enumerate(fig.get("paper", [])):
            _check_paper_entry(f"{path}: figures[{i}].paper[{j}]", entry, fig["type"])
    return tuple(figures)


def _check_figure_shape(where: str, fig: dict) -> None:
    """The keys that say how a figure is drawn: hue, labels, ylim, and the curves-only ones."""
    hue = fig.get("hue")
    if isinstance(hue, list) and (not hue or not all(isinstance(k, str) for k in hue)):
        raise SweepConfigError(
            f"{where}.hue must be a key or a non-empty array of keys, got {hue!r}"
        )
    bad = {k: v for k, v in fig.get("labels", {}).items() if not isinstance(v, str) or not v}
    if bad:
        raise SweepConfigError(f"{where}.labels must map values to words (strings); bad: {bad}")
    ylim = fig.get("ylim")
    if ylim is not None and not (
        len(ylim) == 2 and all(_is_number(v) for v in ylim) and ylim[0] < ylim[1]
    ):
        raise SweepConfigError(f"{where}.ylim must be [low, high] with low < high, got {ylim!r}")
    if fig["type"] == "curves":
        if fig.get("x", "episode") not in CURVES_X:
            raise SweepConfigError(
                f"{where}.x of a curves figure must be one of {list(CURVES_X)}, got {fig['x']!r}"
            )
        per_seed = [k for k in ("panel", "hue", "ylim") if k in fig] + (["x"] if "x" in fig else [])
        if per_seed and not fig.get("seeds"):
            raise SweepConfigError(
                f"{where}: {', '.join(per_seed)} of a curves figure draw each seed as its own "
                "line: set seeds = true"
            )
    else:
        given = [k for k in CURVES_ONLY if k in fig]
        if given:
            raise SweepConfigError(
                f"{where}: {', '.join(given)} {'is' if len(given) == 1 else 'are'} for curves "
                "figures only"
            )


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _check_paper_entry(where: str, entry, figure_type: str) -> None:
    """One [[figures.paper]] table: a label and either a line (y) or markers (values)."""
    if not isinstance(entry, dict):
        raise SweepConfigError(f"{where} must be a table with label and y or values")
    _check_keys(where, entry, PAPER_KEYS, numbers=("y",))
    if not entry.get("label"):
        raise SweepConfigError(
            f'{where} needs a label (the legend entry, e.g. "paper (authors\' table)")'
        )
    if ("y" in entry) == ("values" in entry):
        raise SweepConfigError(
            f"{where} needs exactly one of y (a reference line) or values (markers at x categories)"
        )
    bad = [k for k, v in entry.get("values", {}).items() if not _is_number(v)]
    if bad or ("values" in entry and not entry["values"]):
        raise SweepConfigError(
            f"{where}.values must map x categories to numbers; bad: {bad or 'empty'}"
        )
    if figure_type == "curves" and ("values" in entry or "hue" in entry):
        raise SweepConfigError(
            f"{where}: a curves figure takes reference lines (y, group), not values or hue"
        )
    if figure_type == "scores" and "group" in entry:
        raise SweepConfigError(
            f"{where}: group is for curves figures; a scores figure places markers with values and "
            "hue"
        )


def load_sweep(path) -> SweepSpec:
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise SweepConfigError(f"{path}: cannot read: {exc}") from exc
    except tomllib.TOMLDecodeError as exc:
        raise SweepConfigError(f"{path}: not valid TOML: {exc}") from exc
    for key in data:
        if key not in TOP_LEVEL:
            raise SweepConfigError(
                f"{path}: unknown top-level key {key!r}; allowed: {', '.join(TOP_LEVEL)}"
            )
    for key in ("base", "grid", "quick"):
        if not isinstance(data.get(key, {}), dict):
            raise SweepConfigError(f"{path}: [{key}] must be a table")
    exclude = data.get("exclude", [])
    if not isinstance(exclude, list) or not all(isinstance(e, dict) for e in exclude):
        raise SweepConfigError(f"{path}: exclude must be an array of tables")
    axes = tuple(
        _axis(path, name, values) for name, values in flatten(data.get("grid", {})).items()
    )
    quick = dict(data.get("quick", {}))
    quick_grid = quick.pop("grid", {})
    if not isinstance(quick_grid, dict):
        raise SweepConfigError(f"{path}: [quick.grid] must be a table")
    quick_axes = tuple(_axis(path, name, values) for name, values in flatten(quick_grid).items())
    for axis in quick_axes:
        if axis.name not in {a.name for a in axes}:
            raise SweepConfigError(
                f"{path}: [quick.grid] {axis.name} is not an axis of [grid]; axes: "
                f"{', '.join(a.name for a in axes)}"
            )
    return SweepSpec(
        name=path.stem,
        path=path,
        description=str(data.get("description", "")),
        base=flatten(data.get("base", {})),
        axes=axes,
        exclude=tuple(flatten(e) for e in exclude),
        quick=flatten(quick),
        figures=_check_figures(path, data.get("figures", [])),
        quick_axes=quick_axes,
    )
