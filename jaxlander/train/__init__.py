"""Training: the Python env loop around a learner, and what a run needs to survive.

  sarsa, dqn       the trainers: one Python loop, one jitted call per vector-env step
  dqn_config       DQNConfig and the presets (paper, paper-code, fast), epsilon schedules
  evaluate         the evaluation protocol (greedy, held-out seeds, 95% CI); DQN stops on it
  result           TrainResult / SeedRun: what every trainer returns
  checkpoint       any pytree as .npz + JSON, no pickle
  resume           checkpoint cadence, env replay on --resume, Ctrl-C, metrics.csv
  run_checkpoints  a run folder's last two checkpoints and run.json; the one a resume takes
  metrics_log      a CSV written as the run goes
  xla_threads      XLA's CPU thread setup for many tiny jitted calls
  random_baseline  the uniform random agent's 'training': its episodes of play, learning nothing

May import: jaxlander.agents, jaxlander.env and the shared top-level modules. Nothing above.
"""
