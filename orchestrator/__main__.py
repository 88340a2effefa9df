"""`python -m orchestrator` is the `dany` command."""

import sys

from orchestrator.cli import main

sys.exit(main())
