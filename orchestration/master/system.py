"""System description: FMU instances, start values and checked connections.

A :class:`System` is plain data about a co-simulation: which FMUs take part (under which
instance names), which start values to apply, which output drives which input, and, where an
FMU's ModelStructure does not say the truth, which inputs its outputs depend on. It knows
the FMUs (FMI 2.0 or FMI 3.0 co-simulation, mixed at will) only through their
modelDescription.xml (read with fmpy), which is enough to check a connection when it is made,
in the manner of libcosim: an unknown variable, a wrong causality, types that do not correspond
(:func:`~.fmi.connection_problem`) or an input driven twice is an error at ``connect`` time,
not at step 3000.

Running a system is the job of :class:`~orchestration.master.execution.Execution`; reading and
writing one as SSP that of :mod:`orchestration.master.ssp`.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Iterator

from fmpy.model_description import ModelDescription, ModelVariable

from .archives import check_model_identifier
from .errors import (
    ArchiveError,
    CausalityError,
    DependencyError,
    InputAlreadyConnectedError,
    StartValueError,
    SystemDescriptionError,
    TypeMismatchError,
    UnknownVariableError,
)
from .fmi import FmiVersion, connection_problem, unsupported, version_of
from .fmu_files import model_description
from .refs import Connection, RefLike, VariableRef
from .values import coerce_value

__all__ = ["System", "Component"]


@dataclass(eq=False)
class Component:
    """An FMU instance of a system: its name, FMU file, parsed modelDescription and FMI version
    (:attr:`fmi`, the table of :mod:`.fmi`)."""

    name: str
    fmu_path: Path
    model_description: ModelDescription = field(repr=False)
    variables: dict[str, ModelVariable] = field(init=False, repr=False)
    fmi: FmiVersion = field(init=False, repr=False)

    def __post_init__(self) -> None:
        self.variables = {v.name: v for v in self.model_description.modelVariables}
        self.fmi = version_of(self.model_description)

    def storage(self, name: str) -> str:
        """The storage (:data:`~.fmi.STORAGES`) of variable ``name``'s values."""
        return self.fmi.storage(self.variables[name])

    def unsupported(self, name: str) -> str | None:
        """Why the master cannot exchange, set or record variable ``name`` (an FMI 3.0 array or
        clock), or None."""
        return unsupported(self.variables[name], self.fmi)

    def variables_with(self, causality: str) -> list[ModelVariable]:
        """The variables of the given causality, in modelDescription order."""
        return [v for v in self.model_description.modelVariables if v.causality == causality]


def _can_set_start(variable: ModelVariable) -> bool:
    """FMI 2.0 section 3.2.3 (FMI 3.0 alike): what may be set before initialization mode.

    variability != constant and initial in (exact, approx), or an input. The default of
    ``initial`` is exact for parameters (and FMI 3.0's structural parameters) and calculated
    for outputs and locals.
    """
    if variable.variability == "constant" or variable.causality in ("independent", "calculatedParameter"):
        return False
    if variable.causality in ("parameter", "input"):
        return True
    return variable.initial in ("exact", "approx")


class System:
    """FMU instances, start values and connections of a co-simulation.

    Parameters
    ----------
    name : str, optional
        Name of the system (used as the SSD system name).

    Examples
    --------
    >>> system = System()
    >>> system.add_instance("plant", "DualArmPlant.fmu")          # doctest: +SKIP
    >>> system.add_instance("controller", "MimoFsmcController.fmu")  # doctest: +SKIP
    >>> system.connect("plant.theta[1]", "controller.theta[1]")    # doctest: +SKIP
    >>> system.set_start("plant.noise_std", 0.0)                    # doctest: +SKIP
    """

    def __init__(self, name: str = "system"):
        self.name = name
        self._components: dict[str, Component] = {}
        self._starts: dict[VariableRef, Any] = {}
        self._sources: dict[VariableRef, VariableRef] = {}  # target input -> source output
        # the user's statements in place of the ModelStructure's: instances without any
        # feedthrough, and single outputs -> the inputs (names) they depend on directly
        self._no_feedthrough: set[str] = set()
        self._dependencies: dict[VariableRef, frozenset[str]] = {}

    def copy(self) -> "System":
        """An independent copy: its start values, connections and dependency statements are its
        own to change; the instances (their FMU files and parsed modelDescriptions, which are
        only read) are shared."""
        other = System(self.name)
        other._components = dict(self._components)
        other._starts = dict(self._starts)
        other._sources = dict(self._sources)
        other._no_feedthrough = set(self._no_feedthrough)
        other._dependencies = dict(self._dependencies)
        return other

    # ------------------------------------------------------------------ instances
    def add_instance(self, name: str, fmu_path: str | os.PathLike, *, validate: bool = True,
                     feedthrough: bool = True) -> Component:
        """Add an instance of an FMI 2.0 or FMI 3.0 co-simulation FMU.

        Parameters
        ----------
        name : str
            Instance name: unique, non-empty, without dots.
        fmu_path : path-like
            The .fmu file (or an extracted FMU directory).
        validate : bool, optional
            Validate the modelDescription with fmpy (default True).
        feedthrough : bool, optional
            False states that no output of this instance depends directly on any input, in
            steps and in initialization mode alike, whatever its ModelStructure says (see
            :meth:`set_feedthrough`). Default True: the ModelStructure's dependencies.

        Returns
        -------
        Component

        Raises
        ------
        SystemDescriptionError
            Bad or duplicate name, unreadable FMU, or not an FMI 2.0 or 3.0 co-simulation FMU.
        """
        if not isinstance(name, str) or not name or "." in name or name != name.strip():
            raise SystemDescriptionError(
                f"instance name {name!r} is invalid: it must be a non-empty string without dots or "
                "surrounding spaces (the instance is what comes before the first dot of 'instance.variable')"
            )
        if name in self._components:
            raise SystemDescriptionError(f"an instance named '{name}' already exists")
        path = Path(fmu_path)
        try:
            md = model_description(path, validate=validate)   # read within the limits, entities refused
        except ArchiveError as exc:
            raise ArchiveError(f"instance '{name}': {exc}") from None
        except Exception as exc:  # fmpy raises bare Exceptions and ValidationError
            raise SystemDescriptionError(f"instance '{name}': cannot read the FMU {path}: {exc}") from exc
        if version_of(md) is None or md.coSimulation is None:
            raise SystemDescriptionError(
                f"instance '{name}': {path} is not an FMI 2.0 or 3.0 co-simulation FMU "
                f"(fmiVersion={md.fmiVersion!r}, co-simulation={md.coSimulation is not None})"
            )
        check_model_identifier(md.coSimulation.modelIdentifier, f"instance '{name}': {path}")
        component = Component(name, path, md)
        self._components[name] = component
        if not feedthrough:
            self.set_feedthrough(name, False)
        return component

    @property
    def instances(self) -> tuple[str, ...]:
        """Instance names, in the order they were added."""
        return tuple(self._components)

    def component(self, name: str) -> Component:
        """The :class:`Component` of instance ``name`` (``SystemDescriptionError`` if unknown)."""
        try:
            return self._components[name]
        except KeyError:
            raise SystemDescriptionError(
                f"no instance named '{name}' (instances: {', '.join(self._components) or 'none'})"
            ) from None

    def components(self) -> Iterator[Component]:
        """Iterate over the components in the order they were added."""
        return iter(self._components.values())

    def find_variable(self, ref: RefLike) -> ModelVariable | None:
        """The ModelVariable named by ``ref``, or None if the instance or variable is unknown.

        A name without an instance part (``"y"``) raises ``SystemDescriptionError``.
        """
        ref = _parse(ref)
        component = self._components.get(ref.instance)
        return None if component is None else component.variables.get(ref.name)

    def variable(self, ref: RefLike) -> ModelVariable:
        """The ModelVariable named by ``ref`` (``SystemDescriptionError`` if unknown or not of
        the form ``"instance.variable"``)."""
        ref = _parse(ref)
        component = self.component(ref.instance)
        try:
            return component.variables[ref.name]
        except KeyError:
            raise SystemDescriptionError(f"instance '{ref.instance}' has no variable '{ref.name}'") from None

    def outputs(self, instance: str | None = None) -> list[VariableRef]:
        """All outputs of one instance, or of all instances (system order, then modelDescription order)."""
        names = [instance] if instance is not None else list(self._components)
        return [
            VariableRef(n, v.name) for n in names for v in self.component(n).variables_with("output")
        ]

    def inputs(self, instance: str | None = None) -> list[VariableRef]:
        """All inputs of one instance, or of all instances."""
        names = [instance] if instance is not None else list(self._components)
        return [VariableRef(n, v.name) for n in names for v in self.component(n).variables_with("input")]

    # ------------------------------------------------------------------ start values
    def set_start(self, ref: RefLike, value: Any) -> None:
        """Set the start value of a variable, applied before initialization mode.

        Parameters
        ----------
        ref : str or VariableRef
            ``"instance.variable"``; a parameter, an input, or a variable with
            ``initial="exact"`` or ``"approx"`` (FMI 2.0 and 3.0).
        value : float, int, bool, str or bytes
            Converted to the variable's type (an Enumeration also takes an item name; an FMI
            3.0 Binary takes bytes).

        Raises
        ------
        StartValueError
            Unknown variable, a variable that may not be set (or an FMI 3.0 array or clock), a
            value of the wrong type, a value outside the variable's declared ``min``/``max``
            (on the variable or its declaredType) or its C type's range (the FMI 3.0 integer
            types, Float32), or no item of its enumeration (by value or by name).
        """
        ref, value = self.coerce_start(ref, value)
        self._starts[ref] = value

    def coerce_start(self, ref: RefLike, value: Any) -> tuple[VariableRef, Any]:
        """The reference and the value :meth:`set_start` would store, checked as it checks them
        (raises its :class:`StartValueError`), the system left as it is."""
        ref = _parse(ref, StartValueError)
        variable = self.find_variable(ref)
        if variable is None:
            raise StartValueError(f"cannot set the start value of {ref}: {self._why_unknown(ref)}")
        component = self._components[ref.instance]
        if not _can_set_start(variable):
            raise StartValueError(
                f"cannot set the start value of {ref}: {_a(variable.causality)} with "
                f"variability={variable.variability!r}, initial={variable.initial!r} may not be set "
                f"({component.fmi.name} allows parameters, inputs and variables with initial exact or approx)"
            )
        why = component.unsupported(ref.name)
        if why is not None:
            raise StartValueError(f"cannot set the start value of {ref}: it is {why}")
        try:
            return ref, coerce_value(variable, value)
        except (TypeError, ValueError) as exc:
            raise StartValueError(f"cannot set {ref} ({variable.type}) to {value!r}: {exc}") from None

    @property
    def start_values(self) -> dict[VariableRef, Any]:
        """A copy of the start values, in the order they were set."""
        return dict(self._starts)

    # ------------------------------------------------------------------ connections
    def connect(self, source: RefLike, target: RefLike) -> Connection:
        """Connect an output to an input, checking the connection now.

        Parameters
        ----------
        source : str or VariableRef
            ``"instance.variable"`` of an output.
        target : str or VariableRef
            ``"instance.variable"`` of an input not yet driven by another output.

        Returns
        -------
        Connection

        Raises
        ------
        UnknownVariableError, CausalityError, TypeMismatchError, InputAlreadyConnectedError
            Subclasses of :class:`~orchestration.master.errors.InvalidConnectionError`; the message
            names both ends. A name without an instance part is an ``UnknownVariableError``.
            Types that do not correspond (:func:`~.fmi.connection_problem`; an FMI 3.0 array or
            clock at either end) are a ``TypeMismatchError`` naming both types, with their FMI
            versions when the two FMUs' versions differ.
        """
        try:
            src, dst = VariableRef.parse(source), VariableRef.parse(target)
        except ValueError as exc:
            raise UnknownVariableError(source, target, str(exc)) from None
        src_var, dst_var = self.find_variable(src), self.find_variable(dst)
        for ref, var in ((src, src_var), (dst, dst_var)):
            if var is None:
                raise UnknownVariableError(src, dst, f"{ref}: {self._why_unknown(ref)}")
        if src_var.causality != "output":
            raise CausalityError(src, dst, f"the source {src} is {_a(src_var.causality)}, not an output")
        if dst_var.causality != "input":
            raise CausalityError(src, dst, f"the target {dst} is {_a(dst_var.causality)}, not an input")
        src_fmi, dst_fmi = self._components[src.instance].fmi, self._components[dst.instance].fmi
        for ref in (src, dst):
            why = self._components[ref.instance].unsupported(ref.name)
            if why is not None:
                raise TypeMismatchError(src, dst, f"{ref} is {why}")
        problem = connection_problem(src_var, src_fmi, dst_var, dst_fmi)
        if problem is not None:
            versions = src_fmi is not dst_fmi
            types = (f"{src} is {src_var.type}{f' ({src_fmi.name})' if versions else ''} but {dst} is "
                     f"{dst_var.type}{f' ({dst_fmi.name})' if versions else ''}")
            raise TypeMismatchError(src, dst, f"{types}: {problem}" if problem else types)
        if dst in self._sources:
            raise InputAlreadyConnectedError(src, dst, f"{dst} is already driven by {self._sources[dst]}")
        self._sources[dst] = src
        return Connection(src, dst)

    @property
    def connections(self) -> tuple[Connection, ...]:
        """The connections, in the order they were made."""
        return tuple(Connection(src, dst) for dst, src in self._sources.items())

    def source_of(self, target: RefLike) -> VariableRef | None:
        """The output driving input ``target``, or None if it is unconnected."""
        return self._sources.get(_parse(target))

    def unconnected_inputs(self) -> list[VariableRef]:
        """The inputs that no connection drives (they keep their start values)."""
        return [ref for ref in self.inputs() if ref not in self._sources]

    # ------------------------------------------------------------------ direct feedthrough
    def set_feedthrough(self, instance: str, feedthrough: bool) -> None:
        """State whether any output of ``instance`` depends directly on its inputs.

        Parameters
        ----------
        instance : str
            An instance of the system.
        feedthrough : bool
            False: no output depends directly on any input (in steps and in initialization
            mode), whatever the FMU's ModelStructure says; this replaces earlier
            :meth:`set_dependencies` statements for the instance. True: take the
            ModelStructure's dependencies again, forgetting every statement made for it.

        Raises
        ------
        SystemDescriptionError
            Unknown instance.

        Notes
        -----
        Many exporters declare no output dependencies, which FMI 2.0 and 3.0 read as "every
        output depends on every input": an FMU without feedthrough then closes an algebraic loop
        that Gauss-Seidel refuses. Stating the truth here opens it.
        """
        self.component(instance)  # SystemDescriptionError if unknown
        if not isinstance(feedthrough, bool):
            raise TypeError(f"feedthrough must be True or False, not {feedthrough!r}")
        self._forget_dependencies(instance)
        if not feedthrough:
            self._no_feedthrough.add(instance)

    def set_dependencies(self, output: RefLike, inputs: Iterable[RefLike]) -> None:
        """State that ``output`` depends directly on exactly ``inputs`` (of its own instance).

        Parameters
        ----------
        output : str or VariableRef
            ``"instance.variable"`` of an output.
        inputs : iterable of str or VariableRef
            ``"instance.variable"`` of inputs of the same instance; empty: no direct
            feedthrough. Used in place of the ModelStructure's ``Outputs`` and
            ``InitialUnknowns`` dependencies of this output.

        Raises
        ------
        DependencyError
            ``output`` is not an output, an input is not an input or belongs to another
            instance, or ``inputs`` is a single string.
        SystemDescriptionError
            An unknown instance or variable, or a name without an instance part.

        Notes
        -----
        On an instance declared without feedthrough (:meth:`set_feedthrough`), the statement
        refines that one: the instance's other outputs keep no dependencies.
        """
        ref = _parse(output)
        variable = self.variable(ref)
        if variable.causality != "output":
            raise DependencyError(f"cannot declare the dependencies of {ref}: it is {_a(variable.causality)}, "
                                  "not an output")
        if isinstance(inputs, (str, VariableRef)):
            raise DependencyError(f"the dependencies of {ref} are a list of inputs, not the single {inputs!r}")
        names = []
        for item in inputs:
            dependency = _parse(item)
            if dependency.instance != ref.instance:
                raise DependencyError(f"{ref} cannot depend on {dependency}: an output depends directly only "
                                      f"on inputs of its own instance '{ref.instance}'")
            dependency_variable = self.variable(dependency)
            if dependency_variable.causality != "input":
                raise DependencyError(f"{ref} cannot depend on {dependency}: it is "
                                      f"{_a(dependency_variable.causality)}, not an input")
            names.append(dependency.name)
        if ref.instance in self._no_feedthrough:  # refine: the other outputs keep none
            self._no_feedthrough.discard(ref.instance)
            for other in self.outputs(ref.instance):
                self._dependencies[other] = frozenset()
        self._dependencies[ref] = frozenset(names)

    def dependencies(self, output: RefLike) -> frozenset[str] | None:
        """The inputs (names) of its instance that ``output`` was declared to depend on directly,
        or None if nothing was declared (then the modelDescription's ModelStructure holds)."""
        ref = _parse(output)
        if ref.instance in self._no_feedthrough:
            return frozenset()
        return self._dependencies.get(ref)

    @property
    def without_feedthrough(self) -> tuple[str, ...]:
        """The instances declared without feedthrough (``feedthrough=False``), in system order."""
        return tuple(name for name in self._components if name in self._no_feedthrough)

    @property
    def declared_dependencies(self) -> dict[VariableRef, frozenset[str]]:
        """A copy of the single outputs' statements of :meth:`set_dependencies` (output -> input
        names); instances in :attr:`without_feedthrough` are not listed here."""
        return dict(self._dependencies)

    def _forget_dependencies(self, instance: str) -> None:
        self._no_feedthrough.discard(instance)
        for ref in [r for r in self._dependencies if r.instance == instance]:
            del self._dependencies[ref]

    # ------------------------------------------------------------------ helpers
    def _why_unknown(self, ref: VariableRef) -> str:
        if ref.instance not in self._components:
            known = ", ".join(self._components) or "none"
            return f"there is no instance '{ref.instance}' (instances: {known})"
        return f"instance '{ref.instance}' has no variable '{ref.name}'"

    def __repr__(self) -> str:
        return (
            f"System({self.name!r}, instances={list(self._components)}, "
            f"connections={len(self._sources)}, start_values={len(self._starts)})"
        )


def _parse(ref: RefLike, error: type[SystemDescriptionError] = SystemDescriptionError) -> VariableRef:
    """``VariableRef.parse``, raising the master's ``error`` for a name without an instance part."""
    try:
        return VariableRef.parse(ref)
    except ValueError as exc:
        raise error(f"{exc} (a variable is named 'instance.variable')") from None


def _a(word: str) -> str:
    """``word`` with its indefinite article ("an input", "a parameter")."""
    return f"{'an' if word[:1].lower() in 'aeiou' else 'a'} {word}"
