"""Training: the Python env loop around a learner, and what a run needs to survive.

  sarsa_trainer, dqn_trainer  the trainers: one Python loop, one jitted call per vector-env step
  dqn_loop         the DQN loop's state (one named tree) and what a checkpoint saves of it
  dqn_config       DQNConfig and the presets (paper, paper-code, fast), epsilon schedules
  progress         the trainers' progress bar
  eval_protocol    the evaluation protocol (greedy, held-out seeds, 95% CI); DQN stops on it
  result           TrainResult / SeedRun: what every trainer returns
  checkpoint       any pytree as .npz + JSON, no pickle
  loop_checkpoints the trainers' one checkpoint-and-resume path (each supplies its tree)
  resume           checkpoint cadence, env replay on --resume, Ctrl-C, metrics.csv
  run_checkpoints  a run folder's last two checkpoints and run.json; the one a resume takes
  metrics_log      a CSV written as the run goes
  xla_threads      XLA's CPU thread setup for many tiny jitted calls
  random_baseline  the uniform random agent's 'training': its episodes of play, learning nothing

May import: jaxlander.agents, jaxlander.env and the shared top-level modules. Nothing above.
"""
