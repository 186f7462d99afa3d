"""The FMI 2.0 and 3.0 co-simulation FMUs of the project: thin adapters over ``plant`` and ``controller``.

``fmus.runtime``       the adapter base, the only part of this package an FMU embeds;
``fmus/c/``            the C of the FMUs' native entry points (package data);
``fmus.plant_fmu``, ``fmus.controller_fmu``, ``fmus.trajectory_fmu``: the three adapters, each a
                       variable table and the hooks that call its library;
``fmus.packaging``     the builder (never embedded): ``build_fmu`` for any adapter,
                       ``build_all`` for the project's three FMUs.
"""
