"""Two products, kept apart: ``orchestration.master``, a generic FMI 2.0 co-simulation master on
fmpy, and ``orchestration.dualarm``, the dual-arm application built on it (the closed loop of the
three FMUs, the monolithic reference, the figures, the ``dualarm`` command line)."""
