"""The paper's own figures that claims.py judges our cells against (from the paper and NOTES.md)."""

# The authors' greedy score of their clean 5x4y Sarsa table under each random-force regime.
AUTHORS_FORCE = {
    "regular_00": 159,
    "regular_01": 162,
    "regular_10": 170,
    "regular_11": 171,
    "medium": 85,
    "large": 24,
}
FORCES = tuple(AUTHORS_FORCE)
# The authors' own greedy evaluation of their clean 5x4y table (NOTES.md).
AUTHORS_CLEAN_GREEDY = 161
# (hidden units, the authors' rolling-100 training mean) of each DQN width.
PAPER_DQN = (("128,128", 205), ("64,64", 178), ("256,256", 190))
