"""`python -m analyser ...`: the command line, as the `analyser` command."""

import sys

from .io.cli import main

sys.exit(main())
