"""One colour per hue of a figure (a bar's variant, a curve's group)."""

from __future__ import annotations


def hue_color(j: int, n: int):
    """The colour of hue j of n: matplotlib's 10-colour cycle, or tab20 past 10 hues (the cycle
    repeats after 10, and two hues of one colour would read as one)."""
    if n <= 10:
        return f"C{j}"
    if n > 20:
        raise ValueError(f"a figure of {n} hues: at most 20 can each have a colour of their own")
    from matplotlib import colormaps

    return colormaps["tab20"](j)
