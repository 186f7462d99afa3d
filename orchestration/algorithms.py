"""Co-simulation algorithms: in which order values are exchanged at a communication point.

An :class:`Algorithm` decides the *data exchange*; the :class:`~orchestration.execution.Execution`
performs it. At each communication point t_k the execution runs the algorithm's list of
:class:`Transfer` s (read these outputs of instance A, set these inputs of instance B, ...),
then steps every FMU from t_k to t_k + h. The transfers are asked for once, in
:meth:`Algorithm.setup`, and compiled by the execution into batched FMI calls, so the hot loop
does no graph work.

Two algorithms are provided:

* :class:`GaussSeidel` (default): outputs are read and inputs set in the order of the
  direct-feedthrough graph, so a value crosses any chain of feedthrough FMUs within the same
  communication point (no artificial delay). A cycle of direct feedthrough is an algebraic
  loop and raises :class:`~orchestration.errors.AlgebraicLoopError` in ``setup``.
* :class:`Jacobi`: every output is read before any input is set, so each connection adds one
  communication step of delay, whatever the graph.

The direct-feedthrough graph comes from each modelDescription's ModelStructure (FMI 2.0,
section 2.2.8): an output's ``dependencies`` lists the inputs it depends on directly; ``""``
means none; a missing attribute means *all* inputs.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import Iterable, Literal, Protocol, Sequence, runtime_checkable

from .errors import AlgebraicLoopError
from .system import System, VariableRef

logger = logging.getLogger(__name__)


@dataclass(frozen=True, slots=True)
class Transfer:
    """One batch of the data exchange: read (``"get"``) or set (``"set"``) variables of one instance.

    A ``"set"`` sets each input to the value last read from the output that drives it.
    """

    kind: Literal["get", "set"]
    instance: str
    names: tuple[str, ...]

    def __str__(self) -> str:
        return f"{self.kind} {self.instance}.{{{', '.join(self.names)}}}"


@dataclass(frozen=True)
class Network:
    """What an algorithm orders: the variables read, the connections and the feedthrough.

    Attributes
    ----------
    instances : tuple of str
        Instance names, in system order.
    reads : tuple of VariableRef
        Variables read at every communication point: every connected output, plus those an
        observer records.
    sources : dict
        Connected input -> the output driving it.
    feedthrough : dict
        Read variable -> the connected inputs of its instance it depends on directly.
    initial_feedthrough : dict
        The same in initialization mode (from ModelStructure/InitialUnknowns where given).
    """

    instances: tuple[str, ...]
    reads: tuple[VariableRef, ...]
    sources: dict[VariableRef, VariableRef]
    feedthrough: dict[VariableRef, frozenset[str]]
    initial_feedthrough: dict[VariableRef, frozenset[str]]

    @classmethod
    def from_system(cls, system: System, observed: Iterable[VariableRef] = ()) -> "Network":
        """Build the network of ``system``; ``observed`` are extra variables to read.

        Variables that are not outputs (an input, a local, a parameter) are read after all of
        their instance's inputs have been set.
        """
        # instance order, then modelDescription order: batches list variables as the FMU does
        position = {
            VariableRef(c.name, v.name): (i, j)
            for i, c in enumerate(system.components())
            for j, v in enumerate(c.model_description.modelVariables)
        }
        sources = {c.target: c.source for c in sorted(system.connections, key=lambda c: position[c.target])}
        reads = dict.fromkeys(sorted({*sources.values(), *observed}, key=position.__getitem__))
        connected: dict[str, set[str]] = {name: set() for name in system.instances}
        for target in sources:
            connected[target.instance].add(target.name)

        feedthrough: dict[VariableRef, frozenset[str]] = {}
        initial: dict[VariableRef, frozenset[str]] = {}
        for name in system.instances:
            component = system.component(name)
            md = component.model_description
            steady = {u.variable.name: u for u in md.outputs}
            init = {u.variable.name: u for u in md.initialUnknowns}
            for ref in (r for r in reads if r.instance == name):
                all_inputs = frozenset(connected[name])
                variable = system.variable(ref)
                if variable.causality != "output" or ref.name not in steady:
                    feedthrough[ref] = initial[ref] = all_inputs
                    continue
                feedthrough[ref] = _dependencies(steady[ref.name], connected[name])
                unknown = init.get(ref.name, steady[ref.name])
                initial[ref] = _dependencies(unknown, connected[name])
        return cls(system.instances, tuple(reads), sources, feedthrough, initial)


def _dependencies(unknown, connected_inputs: set[str]) -> frozenset[str]:
    """The connected inputs an Unknown depends on (no ``dependencies`` attribute: all inputs)."""
    if unknown.dependencies is None:
        return frozenset(connected_inputs)
    return frozenset(
        v.name for v in unknown.dependencies if v.causality == "input" and v.name in connected_inputs
    )


def dependency_schedule(network: Network, initial: bool = False) -> list[Transfer]:
    """Order the exchange along the direct-feedthrough graph, in as few batches as possible.

    The graph has a node per read variable ("get") and per connected input ("set"), an edge
    from each output to the inputs it drives, and an edge from an input to each output of its
    instance that depends on it directly. It is sorted topologically; ready reads are done
    first (one batch per instance; a variable that no input waits for joins its instance's
    later read, if there is one), then the inputs of one instance whose inputs are all ready
    (or, if none is complete, the largest ready group), and so on. Reading an instance's
    feedthrough outputs *after* setting its inputs is what makes the new inputs visible
    downstream within the same communication point.

    Parameters
    ----------
    network : Network
    initial : bool, optional
        Use the initialization-mode dependencies (InitialUnknowns).

    Returns
    -------
    list of Transfer

    Raises
    ------
    AlgebraicLoopError
        If the graph has a cycle; the error lists the cycle's variables.
    """
    order = {name: i for i, name in enumerate(network.instances)}
    deps = network.initial_feedthrough if initial else network.feedthrough
    # nodes: ("get", ref) for reads, ("set", ref) for connected inputs
    nodes: list[tuple[str, VariableRef]] = [("get", r) for r in network.reads]
    nodes += [("set", t) for t in network.sources]
    index = {node: i for i, node in enumerate(nodes)}
    succ: list[list[int]] = [[] for _ in nodes]
    pred: list[list[int]] = [[] for _ in nodes]

    def edge(a: int, b: int) -> None:
        succ[a].append(b)
        pred[b].append(a)

    for target, source in network.sources.items():
        edge(index[("get", source)], index[("set", target)])
    for ref in network.reads:
        for name in sorted(deps[ref]):
            edge(index[("set", VariableRef(ref.instance, name))], index[("get", ref)])

    indegree = [len(p) for p in pred]
    ready = {i for i, d in enumerate(indegree) if d == 0}
    pending = {kind: dict.fromkeys(network.instances, 0) for kind in ("get", "set")}
    for kind, ref in nodes:
        pending[kind][ref.instance] += 1
    schedule: list[Transfer] = []
    done = 0

    def emit(kind: str, instance: str, members: list[int]) -> None:
        nonlocal done
        members.sort()
        schedule.append(Transfer(kind, instance, tuple(nodes[i][1].name for i in members)))
        for i in members:
            ready.discard(i)
            for j in succ[i]:
                indegree[j] -= 1
                if indegree[j] == 0:
                    ready.add(j)
        done += len(members)
        pending[kind][instance] -= len(members)

    while True:
        groups: dict[tuple[str, str], list[int]] = {}
        for i in ready:
            kind, ref = nodes[i]
            groups.setdefault((kind, ref.instance), []).append(i)
        emitted = False
        for key in sorted((k for k in groups if k[0] == "get"), key=lambda k: order[k[1]]):
            members = groups[key]
            if len(members) < pending["get"][key[1]]:
                # the instance is read again after its inputs are set: a variable nobody is
                # waiting for (recorded only) joins that later read, saving an FMI call
                members = [i for i in members if succ[i]]
            if members:
                emit("get", key[1], members)
                emitted = True
        if emitted:
            continue
        sets = sorted((k for k in groups if k[0] == "set"), key=lambda k: order[k[1]])
        if not sets:
            break
        complete = [k for k in sets if len(groups[k]) == pending["set"][k[1]]]
        key = complete[0] if complete else max(sets, key=lambda k: len(groups[k]))
        emit("set", key[1], groups[key])

    if done < len(nodes):
        remaining = {i for i in range(len(nodes)) if indegree[i] > 0}
        raise AlgebraicLoopError(_find_cycle(remaining, pred, nodes), "initialization" if initial else "")
    return schedule


def _find_cycle(remaining: set[int], pred: list[list[int]], nodes) -> list[VariableRef]:
    """Walk predecessors inside the unsorted remainder until a node repeats: that is a cycle."""
    node = min(remaining)
    seen: dict[int, int] = {}
    path: list[int] = []
    while node not in seen:
        seen[node] = len(path)
        path.append(node)
        node = next(p for p in pred[node] if p in remaining)
    cycle = path[seen[node]:]
    cycle.reverse()  # predecessors were walked: reverse to data-flow order
    # start on the first read variable (nodes list reads first, in system order)
    start = cycle.index(min(cycle))
    cycle = cycle[start:] + cycle[:start]
    refs = [nodes[i][1] for i in cycle]
    return refs + refs[:1]


def jacobi_schedule(network: Network) -> list[Transfer]:
    """Read every variable of every instance first, then set every connected input."""
    schedule = []
    for kind, refs in (("get", network.reads), ("set", tuple(network.sources))):
        for name in network.instances:
            names = tuple(r.name for r in refs if r.instance == name)
            if names:
                schedule.append(Transfer(kind, name, names))
    return schedule


@runtime_checkable
class Algorithm(Protocol):
    """How the data exchange at a communication point is ordered.

    ``setup`` is called once, before any FMU is loaded, with the checked network; it may raise
    (e.g. :class:`~orchestration.errors.AlgebraicLoopError`). The execution then asks for the
    transfers of initialization mode and of every communication point, compiles them into
    batched FMI calls, and after each exchange steps every FMU from t_k to t_k + h.
    """

    name: str

    def setup(self, network: Network) -> None:
        """Prepare the schedules for ``network``."""

    def initialization_transfers(self) -> Sequence[Transfer]:
        """Transfers done once in initialization mode (initial outputs to inputs)."""

    def communication_transfers(self) -> Sequence[Transfer]:
        """Transfers done at every communication point, before the FMUs step."""


class GaussSeidel:
    """Exchange in direct-feedthrough order: no delay along feedthrough chains.

    An algebraic loop (cycle of direct feedthrough) raises
    :class:`~orchestration.errors.AlgebraicLoopError` in :meth:`setup`.
    """

    name = "gauss-seidel"

    def setup(self, network: Network) -> None:
        self._step = dependency_schedule(network)
        self._initial = dependency_schedule(network, initial=True)

    def initialization_transfers(self) -> list[Transfer]:
        return self._initial

    def communication_transfers(self) -> list[Transfer]:
        return self._step

    def __repr__(self) -> str:
        return "GaussSeidel()"


class Jacobi:
    """Read all outputs at t_k, then set all inputs: one step of delay per connection.

    Initialization still propagates the initial outputs in dependency order, so all inputs
    start consistent; if the initialization graph has a cycle, a warning is logged and the
    initial values are exchanged once, Jacobi-style.
    """

    name = "jacobi"

    def setup(self, network: Network) -> None:
        try:
            self._initial = dependency_schedule(network, initial=True)
        except AlgebraicLoopError as exc:
            logger.warning("%s; initial values are exchanged once without ordering", exc)
            self._initial = jacobi_schedule(network)
        self._step = jacobi_schedule(network)

    def initialization_transfers(self) -> list[Transfer]:
        return self._initial

    def communication_transfers(self) -> list[Transfer]:
        return self._step

    def __repr__(self) -> str:
        return "Jacobi()"


ALGORITHMS = {"gauss-seidel": GaussSeidel, "jacobi": Jacobi}


def make_algorithm(algorithm: str | Algorithm) -> Algorithm:
    """An algorithm instance from a name (``"gauss-seidel"``, ``"jacobi"``) or an instance."""
    if isinstance(algorithm, str):
        try:
            return ALGORITHMS[algorithm.lower()]()
        except KeyError:
            raise ValueError(
                f"unknown algorithm {algorithm!r}; choose one of {', '.join(ALGORITHMS)}"
            ) from None
    if not isinstance(algorithm, Algorithm):
        raise TypeError(f"{algorithm!r} does not implement the Algorithm protocol")
    return algorithm
