"""The ETA's cost model is data derived from the committed cells: measuring it again from
results/ gives the committed figures, and a folder without those cells is refused on one line."""

from __future__ import annotations

import json
from pathlib import Path

from jaxlander.sweep.cost_model import COST_MODEL
from jaxlander.sweep.measure_costs import main, measure

REPO = Path(__file__).resolve().parents[2]


def test_the_committed_figures_are_measured_from_the_committed_cells():
    model = json.loads(COST_MODEL.read_text(encoding="utf-8"))
    assert measure(REPO / "results", model["cells"]) == model["measured"]


def test_a_results_folder_without_the_cells_is_refused_on_one_line(tmp_path, capsys):
    before = COST_MODEL.read_bytes()
    assert main([str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and str(tmp_path) in err[0] and "cost_model.json" in err[0]
    assert COST_MODEL.read_bytes() == before
