"""The sweep engine: TOML grids -> cells -> store -> executors -> outputs. Its command line,
`python -m jaxlander.sweep NAME` (__main__), is jaxlander.cli.sweep_cli.

  catalog     the shipped sweeps: names, descriptions, files
  config      sweep files ([base] + [grid] + [quick] + [[figures]]), read with tomllib
  schema      typed settings of one cell, checked against the dataclasses that consume them;
              the registries of trainers, their configs and the evaluate cells' policies
  cells       one resolved grid point over the seeds, named by a hash of its settings
  cost_model  the figures of a cell's cost, read from sweeps/cost_model.json
  measure_costs  measures those figures from the committed cells (python -m ...)
  store       results/NAME/cells/<hash>/, committed atomically
  lock        one sweep at a time per output folder (OUT/.sweep.lock)
  run         run one cell (train and/or evaluate) in any process: plain data in, files out
  executors   local process pool (workers die with their driver), Ray, inline
  schedule    the longest-first scheduler: reuse, submit, commit, one count of what it did
  sweep_options  what one command asks of its sweeps (SweepOptions) and where its cells run
  driver      one command's sweeps: plans, locks, one run of every cell, each sweep's outputs
  eta         the remaining time, from each cell's cost calibrated on the finished ones
  sweep_outputs  summary.csv, provenance.json (every run kept, each cell's origin)
  figures     curves.png and the [[figures]]: one mark per result, the paper's values beside
  results     a finished sweep's outputs read once: summary.csv as typed rows, returns.csv
  cell_agents a finished train cell's agents, one per seed, as a row of the robustness matrix
  describe    NAME --help: a sweep's grid, budgets and output folder
  display     how a log line or the report shows a path, an interval, a cell's episodes

May import: jaxlander.analysis, jaxlander.train, jaxlander.agents, jaxlander.env and the shared
top-level modules. Never bench or cli.
"""
