"""python -m jaxlander.bench env|dqn|e2e: speed, always beside a baseline measured in the same run.

  env   env steps/s of every backend beside gymnasium's SyncVectorEnv
  dqn   DQN learner timings and seconds to solve, per seed (dqn_solve)
  e2e   one training run per env backend, side by side
  soak  a sweep or training run SIGKILLed at random moments and resumed, against an
        uninterrupted one (soak_targets: the kinds of run it kills)
  compare  whether two output folders hold the same result (timings left out)
  replay  us per DQN update and store call, per replay capacity (replay_timing)
  bench_cli  the dispatcher

May import: jaxlander.analysis, jaxlander.train, jaxlander.agents, jaxlander.env and the shared
top-level modules. Never sweep or cli.
"""
