"""A generic FMI 2.0 and FMI 3.0 co-simulation master on fmpy: any FMUs, from Python.

It knows FMUs only through fmpy and their modelDescription.xml, and imports nothing of the
dual-arm application, the physics, the control law or the FMU builder. FMUs of both versions
may be mixed in one system; what differs between the versions is one table each (:mod:`.fmi`).
Shaped after libcosim: a :class:`System` describes which FMUs take part and how they are
connected (checked when the connection is made), an :class:`Execution` runs it, an
``Algorithm`` (:class:`GaussSeidel`, :class:`Jacobi`) decides in which order values are
exchanged, and observers watch.

Modules, leaves first: ``errors``, ``refs``, ``values`` (import nothing of the project); ``archives``
(FMUs and .ssp files from elsewhere: extracted within limits, their XML without entities); ``fmi``
(the FMI 2.0 and 3.0 tables); ``fmu_files`` (an FMU file's digest and modelDescription, once a
process); ``system``, ``ssp``, ``ssp_writer``, ``network``, ``algorithms``;
``instance``, ``fmu_log``, ``proxy`` and ``proxy_child`` (an FMU in a process of its own),
``posted``, ``exchange``, ``interrupt``, ``timing``, ``loops``, ``stepping``;
``advancing`` (the stepping loops), ``execution``; ``observers``, ``results`` (the CSV format), ``streams`` (result files written while
the run goes), ``parquet`` (the Parquet format, pyarrow), ``formats`` (either), ``recorders``; ``run``
(:func:`simulate`); ``cli`` (``python -m orchestration.master SYSTEM``, not imported here).
"""

from .algorithms import Algorithm, GaussSeidel, Jacobi
from .errors import (
    AlgebraicLoopError,
    ArchiveError,
    CausalityError,
    CosimulationError,
    DependencyError,
    InputAlreadyConnectedError,
    InvalidConnectionError,
    OrchestrationError,
    SSPError,
    StartValueError,
    SystemDescriptionError,
    TypeMismatchError,
    UnknownVariableError,
)
from .execution import Execution
from .interrupt import Interrupted, raise_interrupted
from .loops import LoopSettings
from .observers import Observer, ProgressLog, ProgressObserver, RunInfo
from .recorders import TimeSeriesRecorder
from .refs import Connection, VariableRef
from .formats import read_result
from .results import check_output, partial_path, read_csv, resample, write_csv, write_result
from .run import simulate
from .ssp import read_ssd, read_ssp
from .ssp_writer import write_ssd, write_ssp
from .stepping import StepController
from .system import Component, System
from .timing import TimingReport

__all__ = [
    "System", "Component", "VariableRef", "Connection", "Execution", "simulate", "Algorithm", "GaussSeidel",
    "Jacobi", "LoopSettings", "StepController", "Observer", "RunInfo", "TimeSeriesRecorder", "ProgressObserver", "ProgressLog", "TimingReport",
    "read_ssd", "read_ssp", "write_ssd", "write_ssp", "read_csv", "read_result", "write_csv", "write_result", "partial_path", "check_output",
    "resample",
    "OrchestrationError", "SystemDescriptionError", "StartValueError", "DependencyError", "SSPError", "ArchiveError",
    "InvalidConnectionError", "UnknownVariableError", "CausalityError", "TypeMismatchError", "InputAlreadyConnectedError",
    "AlgebraicLoopError", "CosimulationError", "Interrupted", "raise_interrupted",
]
