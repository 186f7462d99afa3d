"""Rewrite (or with --check, verify) the generated C headers of the models' twins.

Each header is declared beside the Python that defines its layouts (``HEADER`` of the modules
below) and made by :mod:`plant.layout`::

    python scripts/layouts.py            # rewrite them
    python scripts/layouts.py --check    # exit status 1 if one is out of date

The tests (tests/plant/test_layout.py) fail if a committed header is out of date.
"""
from __future__ import annotations

import argparse
import importlib
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))   # the tree this script is in

#: The modules that declare a generated header (``HEADER``), in the order they are written.
MODULES = ("plant.noise", "plant.native", "controller.native", "controller.trajectory_native")


def headers() -> list:
    return [importlib.import_module(name).HEADER for name in MODULES]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="only check; exit status 1 if one is out of date")
    args = parser.parse_args(argv)
    stale = [header for header in headers() if not header.is_current()]
    for header in stale:
        if args.check:
            print(f"{header.path} is out of date: run python scripts/layouts.py", file=sys.stderr)
        else:
            header.write()
            print(f"wrote {header.path}")
    return 1 if stale and args.check else 0


if __name__ == "__main__":
    sys.exit(main())
