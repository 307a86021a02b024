import sys

from jaxlander.cli.sweep_cli import main

sys.exit(main())
