import sys

from jaxlander.cli import main

sys.exit(main())
