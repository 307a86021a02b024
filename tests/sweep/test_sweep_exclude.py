"""A sweep file's exclude: by settings or by an axis's labels, and never silently a no-op."""

import pytest
from tiny_sweeps import TINY_GRID, write

from jaxlander.sweep.config import SweepConfigError, load_sweep


def labels(path):
    return sorted(c.label for c in load_sweep(path).cells((0,)))


def test_an_exclude_may_name_an_axis_by_its_labels_or_a_setting(tmp_path):
    by_axis = write(
        tmp_path, 'exclude = [{ agent = "random", "env.failure" = 0.2 }]\n' + TINY_GRID, "axis.toml"
    )
    by_setting = write(
        tmp_path,
        'exclude = [{ algorithm = "random", "env.failure" = 0.2 }]\n' + TINY_GRID,
        "set.toml",
    )
    assert labels(by_axis) == labels(by_setting) == ["random / 0.0", "sarsa / 0.0", "sarsa / 0.2"]


def test_an_exclude_that_matches_no_cell_is_refused_naming_it(tmp_path):
    path = write(tmp_path, 'exclude = [{ agent = "randomm" }]\n' + TINY_GRID, "typo.toml")
    with pytest.raises(SweepConfigError) as info:
        load_sweep(path).cells((0,))
    msg = str(info.value)
    assert (
        str(path) in msg
        and "exclude[0]" in msg
        and "randomm" in msg
        and "axis names (agent, env.failure)" in msg
    )
