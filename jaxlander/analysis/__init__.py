"""Analysis: what is made from trained agents and finished runs.

  train_outputs    what `train` writes under --out (CSV, JSON, curve.png, agents)
  plots            figures (matplotlib imported inside the functions, headless)
  curves           training curves as numbers: the paper's smoothings, mean and 95% band
  score_bars       a scores figure's bars: CI, seeds as dots, what lies off a clipped axis
  colors           one colour per hue (the 10-colour cycle, tab20 past ten)
  seed_curves      training curves with one thin line per seed, in panels, outliers named
  robustness_matrix  every saved agent under every condition: CSV + heatmap
  episode_gifs     headless GIFs of greedy episodes
  sarsa_results, dqn_results   the deliverables under results/sarsa and results/dqn

May import: jaxlander.train, jaxlander.agents, jaxlander.env and the shared top-level modules.
Never sweep, bench or cli.
"""
