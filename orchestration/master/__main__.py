"""``python -m orchestration.master SYSTEM [options]``: co-simulate an SSP system (:mod:`.cli`)."""
import sys

from .cli import main

if __name__ == "__main__":
    sys.exit(main())
