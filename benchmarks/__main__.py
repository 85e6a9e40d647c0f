"""`python -m benchmarks` from the project's root (`benchmarks.cli`)."""

import sys

from benchmarks.cli import main

sys.exit(main())
