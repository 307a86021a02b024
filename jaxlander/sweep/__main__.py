import sys

from jaxlander.sweep.sweep_cli import main

sys.exit(main())
