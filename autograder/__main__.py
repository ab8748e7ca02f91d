"""Command line: ``python -m autograder {assign,grade,check} ...``."""
import sys

from .cli import main

sys.exit(main())
