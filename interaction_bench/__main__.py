import sys

from interaction_bench.cli import main

sys.exit(main())
