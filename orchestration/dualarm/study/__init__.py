"""``dualarm study``: many co-simulations of the closed loop on Dask distributed, tabulated.

``design`` (factors, grids, Monte Carlo draws, the runs), ``studyfile`` (STUDY.toml),
``onsets`` (the factors that cannot act before the stop), ``execute`` (one run in a worker),
``shipping`` (the FMUs sent to the workers), ``runner`` (the Dask side), ``forking`` (the local
cluster's fork server, started ahead of it), ``scheduler`` (an existing scheduler: its TLS, a
bounded first answer), ``table`` (the rows, runs.parquet and runs.csv, --resume), ``progress``,
``report`` (the summary printed), ``figures``, ``command`` (the subcommand). docs/studies.md
tells how to use it.
"""
