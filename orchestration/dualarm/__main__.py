"""``python -m orchestration.dualarm`` and the ``dualarm`` command: the command line of
:mod:`.cli`, imported when the command runs. A process that imports the command's main module
again without running it (a figure worker, which multiprocessing starts so) loads nothing else."""
import gc
import sys


def main(argv=None) -> int:
    from .cli import main as run
    status = run(argv)
    # The process ends with the command: what it made is left to the operating system rather than walked
    # by the garbage collector as the interpreter finalizes (a third of a second after a study: the
    # objects of Dask, pyarrow and matplotlib). Everything is written and closed by now.
    gc.freeze()
    return status


if __name__ == "__main__":
    sys.exit(main())
