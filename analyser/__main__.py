"""`python -m analyser ...`: the command line, as the `analyser` command."""

import sys

from .io.cli import run

sys.exit(run())
