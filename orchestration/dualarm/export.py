"""The closed loop as an SSP 1.0 package, for other FMI tools (``dualarm export-ssp``).

:func:`export_ssp` writes ``FILE.ssp`` (with :func:`orchestration.master.write_ssp`):

``SystemStructure.ssd``
    The system ``dual_arm_closed_loop``: the components ``trajectory``, ``controller`` and
    ``plant`` (sources ``resources/<model identifier>.fmu``), every input and output as a
    connector, the 21 connections of the closed loop, and one inline parameter binding per
    component holding the value of *every* parameter: the FMU's default, or the value chosen
    with ``controller``/``settings``. The three bindings share the parameter set name
    :data:`~orchestration.master.ssp.PARAMETER_SET`, so a tool that applies parameter sets by
    name (ecos: ``--parameterSet start-values``) applies all of them at once. A
    DefaultExperiment gives the start and stop time (0 s, 6 s); SSP 1.0 has no place for the
    step size (1 ms, in each FMU's DefaultExperiment), so it is written in the system's
    OpenModelica annotation too, which OMSimulator's command line needs and other tools ignore.
``resources/DualArmPlant.fmu``, ``resources/MimoFsmcController.fmu``, ``resources/LoadTrajectory.fmu``
    The FMUs, stored as they are (``fmi=3``: the FMI 3.0 builds, ``resources/DualArmPlant-fmi3.fmu`` ...;
    ``runtime="c"``: the standalone FMUs, ``resources/DualArmPlant-c.fmu`` ..., which a tool runs
    without Python, on Linux and Windows).

The .ssd is valid against the SSP 1.0 schema, uses the prefixes ``ssd:``, ``ssc:`` and ``ssv:``
(tools such as ecos read the elements by those literal names), and the archive is reproducible:
the same FMUs and values give the same bytes.

:func:`fmpy_parameter_set` turns the bindings into the ``parameter_set`` argument of
``fmpy.ssp.simulation.simulate_ssp``, which ignores the bindings of the .ssd itself.
"""
from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import Sequence

from fmus.packaging import build_all
from orchestration.master import System, VariableRef, read_ssp, write_ssp
from orchestration.master.ssp import PARAMETER_SET
from orchestration.master.values import start_value

from .closed_loop import closed_loop
from .settings import Setting

__all__ = ["PARAMETER_SET", "START_TIME", "STOP_TIME", "STEP_SIZE", "closed_loop_with_parameters", "export_ssp",
           "fmpy_parameter_set"]

#: The DefaultExperiment of the exported system and its communication step [s].
START_TIME, STOP_TIME, STEP_SIZE = 0.0, 6.0, 1e-3


def closed_loop_with_parameters(fmu_dir: str | os.PathLike, controller: str = "fsmc",
                                settings: Sequence[Setting] = (), fmi: int = 2, runtime: str = "python") -> System:
    """The closed loop of :func:`~orchestration.dualarm.closed_loop.closed_loop` with every parameter set.

    Each parameter of each FMU (causality ``parameter``, with a start value) gets a start
    value: the FMU's default, unless ``controller`` or ``settings`` chose another. The values
    are in modelDescription order, so the .ssd lists them as the FMUs do. Running the result
    gives the same numbers as running ``closed_loop(fmu_dir, controller, settings)``: the
    FMUs start from these very values anyway.
    """
    chosen = closed_loop(fmu_dir, controller, settings, fmi=fmi, runtime=runtime)
    system = System(chosen.name)
    for component in chosen.components():
        system.add_instance(component.name, component.fmu_path)
    for connection in chosen.connections:
        system.connect(connection.source, connection.target)
    for component in system.components():
        for variable in component.variables_with("parameter"):
            if variable.start is not None:
                system.set_start(VariableRef(component.name, variable.name), start_value(variable))
    for ref, value in chosen.start_values.items():
        system.set_start(ref, value)
    return system


def export_ssp(path: str | os.PathLike, fmu_dir: str | os.PathLike | None = None,
               controller: str = "fsmc", settings: Sequence[Setting] = (), fmi: int = 2,
               runtime: str = "python") -> Path:
    """Write the closed loop as an SSP 1.0 package (see the module docstring).

    Parameters
    ----------
    path : path-like
        The ``.ssp`` file to write (its folder is created; an existing file is replaced).
    fmu_dir : path-like, optional
        Folder holding ``DualArmPlant.fmu``, ``MimoFsmcController.fmu`` and
        ``LoadTrajectory.fmu`` (or the other kinds of ``fmi`` and ``runtime``). Default: build
        them (:func:`fmus.packaging.build_all`) into a temporary folder; pythonfmu FMUs are then
        bound to the Python environment running this function (docs/other-tools.md), standalone
        ones to nothing.
    controller : {"fsmc", "smc"}
        Sets ``controller.fuzzy``.
    settings : sequence of Setting
        Further start values (``--set INSTANCE.VARIABLE=VALUE``).
    fmi : {2, 3}
        The FMI version of the FMUs (built or taken from ``fmu_dir``).
    runtime : {"python", "c"}
        pythonfmu's FMUs or the standalone ones.

    Returns
    -------
    pathlib.Path
        The written file.
    """
    if fmu_dir is None:
        with tempfile.TemporaryDirectory(prefix="dualarm_fmus_") as folder:
            build_all(folder, fmi=fmi, runtime=runtime)
            return export_ssp(path, folder, controller, settings, fmi, runtime)
    system = closed_loop_with_parameters(fmu_dir, controller, settings, fmi, runtime)
    return write_ssp(system, path, default_experiment=(START_TIME, STOP_TIME), step_size=STEP_SIZE)


def fmpy_parameter_set(ssp_path: str | os.PathLike):
    """The parameter bindings of an exported .ssp as one ``fmpy.ssp.ssd.ParameterSet``.

    ``fmpy.ssp.simulation.simulate_ssp`` reads the bindings of the .ssd but applies only its
    ``parameter_set`` argument, whose names are ``component.variable`` and whose values it
    passes to ``float``, ``int`` or ``value != 0.0`` (so the text ``"false"`` would become
    True): the values here are typed accordingly.
    """
    from fmpy.ssp.ssd import Parameter, ParameterSet

    system = read_ssp(ssp_path)  # our reader: the same values our master applies
    parameters = [Parameter(name=str(ref), type=system.variable(ref).type, value=value)
                  for ref, value in system.start_values.items()]
    return ParameterSet(name=PARAMETER_SET, parameters=parameters)
