"""`python -m jaxlander.sweep NAME --help`: what sweep NAME runs, read from its file.

Its description, the grid (each axis and its values, with the --quick replacements), the
budgets ([base] and the [quick] overrides), the figures it draws and where its results go.
Nothing is resolved or imported beyond the TOML file, so this is as fast as --help; `paper
--help` alone resolves every cell, for what the whole run costs by the cost model.
"""

from __future__ import annotations

import textwrap

from jaxlander.sweep.catalog import (
    PAPER_SWEEPS,
    SWEEP_HELP,
    SWEEPS_DIR,
    default_root,
    paper_paths,
    sweep_path,
)
from jaxlander.sweep.config import load_sweep

PROG = "python -m jaxlander.sweep"


def _value(v) -> str:
    if isinstance(v, str):
        return f'"{v}"'
    if isinstance(v, bool):
        return str(v).lower()
    if isinstance(v, list):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    return str(v)


def _settings(flat: dict, indent: str) -> list[str]:
    return [f"{indent}{k} = {_value(v)}" for k, v in flat.items()] or [f"{indent}(none)"]


def _axis_lines(axis, quick_axis) -> list[str]:
    if not axis.is_table:
        lines = [f"  {axis.name}: {', '.join(axis.labels)}"]
    else:
        lines = [f"  {axis.name} ({len(axis.values)} values):"]
        width = max(len(label) for label in axis.labels)
        for label, values in zip(axis.labels, axis.values):
            lines.append(
                f"    {label:<{width}}  "
                f"{', '.join(f'{k} = {_value(v)}' for k, v in values.items())}"
            )
    if quick_axis is not None:
        lines.append(f"    with --quick: {', '.join(quick_axis.labels)}")
    return lines


def _count(spec, quick: bool) -> int:
    return sum(1 for _ in spec.points(quick=quick))


def sweep_help(name: str) -> str:
    if name == "paper":
        return paper_help()
    path = sweep_path(name)
    spec = load_sweep(path)
    quick_axes = {a.name: a for a in spec.quick_axes}
    full, quick = _count(spec, False), _count(spec, True)
    lines = [
        f"usage: {PROG} {name} [--seeds S] [--quick] [--out DIR] [--workers N] [options]",
        f"       (every option: {PROG} --help)",
        "",
    ]
    shipped = path.resolve().parent == SWEEPS_DIR.resolve() and spec.name in SWEEP_HELP
    lines += [
        f"{spec.name}: " + (SWEEP_HELP[spec.name] if shipped else "a sweep file of your own"),
        "",
    ]
    if spec.description:
        lines += textwrap.wrap(" ".join(spec.description.split()), 96) + [""]
    lines += [
        f"file: {path}",
        "",
        f"grid: {full} cells (with --quick: {quick}), each over every seed of --seeds "
        f"(default 0,1,2); the product of:",
    ]
    for axis in spec.axes:
        lines += _axis_lines(axis, quick_axes.get(axis.name))
    if not spec.axes:
        lines.append("  (no [grid]: one cell)")
    if spec.exclude:
        lines.append(
            "  except the cells matching: "
            + "; ".join(
                ", ".join(f"{k} = {_value(v)}" for k, v in ex.items()) for ex in spec.exclude
            )
        )
    lines += [
        "",
        "budgets and settings of every cell ([base]):",
        *_settings(spec.base, "  "),
        "",
        "with --quick (smoke-test budgets, [quick]):",
        *_settings(spec.quick, "  "),
    ]
    if spec.figures:
        lines += [
            "",
            "figures: " + ", ".join(f"{f['name']}.png" for f in spec.figures) + ", curves.png",
        ]
    lines += [
        "",
        f"output: {default_root(False) / spec.name}/ (with --quick: "
        f"{default_root(True) / spec.name}/; --out DIR to choose): summary.csv, the figures, "
        f"provenance.json and cells/<hash>/ (finished cells, kept and reused on the next run)",
    ]
    return "\n".join(lines)


def paper_cost() -> tuple[int, float]:
    """(cells, hours on one core) of a fresh `sweep paper` by the cost model: every cell and
    every train cell an evaluate cell reads, each hash once, over the default seeds."""
    from jaxlander.sweep.cost_model import cost_figures
    from jaxlander.sweep.sweep_options import SweepOptions

    cells = {}
    for path in paper_paths():
        for cell in load_sweep(path).cells(SweepOptions().seeds):
            cells[cell.hash] = cell
            if cell.source is not None:
                cells.setdefault(cell.source.hash, cell.source)
    units = sum(c.cost for c in cells.values())
    return len(cells), units * cost_figures().unit_seconds / 3600


def paper_help() -> str:
    lines = [
        f"usage: {PROG} paper [--seeds S] [--quick] [--out DIR] [--workers N] [options]",
        f"       (every option: {PROG} --help)",
        "",
        "paper: every sweep of the paper (below) on one pool, each cell that several sweeps "
        "share run once, then the report (REPORT.md: the paper's claims beside our numbers).",
        "",
        "sweeps:",
    ]
    total = {False: 0, True: 0}
    for name, path in zip(PAPER_SWEEPS, paper_paths()):
        spec = load_sweep(path)
        counts = {q: _count(spec, q) for q in (False, True)}
        for q in total:
            total[q] += counts[q]
        lines.append(
            f"  {name:<15} {counts[False]:>3} cells (--quick: {counts[True]:>2})  "
            f"{SWEEP_HELP[name]}"
        )
    n_cells, hours = paper_cost()
    lines += [
        f"  {'':<15} {total[False]:>3} cells in all (--quick: {total[True]}); shared cells run "
        f"once",
        "",
        f"A fresh run computes {n_cells} cells (each shared cell, and each train cell an "
        f"evaluate cell reads, once): about {hours:.0f} hours on one core by the cost model "
        "(sweeps/cost_model.json; machines differ up to 3x), half that on 2 workers.",
        "",
        f"Each sweep's grid and budgets: {PROG} NAME --help.",
        "",
        f"output: {default_root(False)}/NAME/ for each sweep, and {default_root(False)}/REPORT.md "
        f"(with --quick: {default_root(True)}/; --out DIR to choose)",
    ]
    return "\n".join(lines)
