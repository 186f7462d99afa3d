"""``python -m orchestration.dualarm`` and the ``dualarm`` command: the command line of
:mod:`.cli`, imported when the command runs. A process that imports the command's main module
again without running it (a figure worker, which multiprocessing starts so) loads nothing else."""
import sys


def main(argv=None) -> int:
    from .cli import main as run
    return run(argv)


if __name__ == "__main__":
    sys.exit(main())
