"""Co-simulation algorithms: in which order values are exchanged at a communication point.

An :class:`Algorithm` decides the *data exchange*; the
:class:`~orchestration.master.execution.Execution` performs it. At each communication point t_k
the execution runs the algorithm's list of :class:`~orchestration.master.network.Transfer` s
(read these outputs of instance A, set these inputs of instance B, ...), then steps every FMU
from t_k to t_k + h. The transfers are asked for once, in
:meth:`Algorithm.setup`, and compiled by the execution into batched FMI calls, so the hot loop
does no graph work.

Two algorithms are provided:

* :class:`GaussSeidel` (default): outputs are read and inputs set in the order of the
  direct-feedthrough graph, so a value crosses any chain of feedthrough FMUs within the same
  communication point (no artificial delay). A cycle of direct feedthrough is an algebraic
  loop and raises :class:`~orchestration.master.errors.AlgebraicLoopError` in ``setup``.
* :class:`Jacobi`: every output is read before any input is set, so each connection adds one
  communication step of delay, whatever the graph.

The direct-feedthrough graph is the :class:`~orchestration.master.network.Network`'s.
"""

from __future__ import annotations

import logging
from typing import Protocol, Sequence, runtime_checkable

from .errors import AlgebraicLoopError
from .network import Network, Transfer
from .refs import VariableRef

__all__ = ["Algorithm", "GaussSeidel", "Jacobi", "ALGORITHMS", "make_algorithm", "dependency_schedule",
           "jacobi_schedule"]

logger = logging.getLogger(__name__)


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
    (e.g. :class:`~orchestration.master.errors.AlgebraicLoopError`). The execution then asks for the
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


class _Scheduled:
    """An algorithm whose exchange is two fixed schedules, made in ``setup``."""

    name = ""
    _initial: list[Transfer]
    _step: list[Transfer]

    def initialization_transfers(self) -> list[Transfer]:
        return self._initial

    def communication_transfers(self) -> list[Transfer]:
        return self._step

    def __repr__(self) -> str:
        return f"{type(self).__name__}()"


class GaussSeidel(_Scheduled):
    """Exchange in direct-feedthrough order: no delay along feedthrough chains.

    An algebraic loop (cycle of direct feedthrough) raises
    :class:`~orchestration.master.errors.AlgebraicLoopError` in :meth:`setup`.
    """

    name = "gauss-seidel"

    def setup(self, network: Network) -> None:
        self._step = dependency_schedule(network)
        self._initial = dependency_schedule(network, initial=True)


class Jacobi(_Scheduled):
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
