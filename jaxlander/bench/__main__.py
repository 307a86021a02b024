import sys

from jaxlander.bench.bench_cli import main

sys.exit(main())
