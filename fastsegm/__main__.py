"""`python -m fastsegm STEP ...`: the same command line as `fastsegm STEP ...` (fastsegm.cli)."""

import sys

from fastsegm.cli import main

if __name__ == "__main__":
    sys.exit(main())
