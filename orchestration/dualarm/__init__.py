"""The dual-arm application on the generic master: the paper's closed loop of the three FMUs.

====================  ========================================================================
``closed_loop``       the system of the three FMUs, with the run's start values
``settings``          ``--set INSTANCE.VARIABLE=VALUE`` and the library parameters they give
``monolithic``        the monolithic reference (scipy), the proof of the co-simulation
``summary``           the table printed after a run
``figures``           the paper's Figs. 5-12 (``data``: the numbers, ``draw``: the drawing)
``export``            the closed loop as an SSP package for other FMI tools
``study``             ``dualarm study``: many co-simulations on Dask, tabulated (docs/studies.md)
``cli``               the ``dualarm`` command line
====================  ========================================================================
"""
