"""python -m jaxlander SUBCOMMAND: one module per subcommand (train, evaluate, render,
robustness, report), each exposing `add_parser(subparsers)`; `main` builds the parser. sweep_cli
is `python -m jaxlander.sweep` (the sweep engine's command line, which also writes the report).

  errors     a user's mistake: one line on stderr and exit 2, found before anything is written
  run_args   the flags every `train ALGO` shares: --checkpoint-every, --resume, the run folder
  config_flags  a settings dataclass's flags, one per field, from the fields' metadata

May import anything below it: sweep, analysis, bench, train, agents, env, shared modules.
Heavy libraries (JAX, Flax, matplotlib, Ray, gymnasium) only inside the commands' `run`: building
the parser and parsing import none of them (tests/cli/test_cli.py checks).
"""
