"""`python -m ndob ...`: the same as the `ndob` command."""

import sys

from ndob.cli import main

if __name__ == "__main__":  # importing it (Sphinx's autosummary does) runs nothing
    sys.exit(main())
