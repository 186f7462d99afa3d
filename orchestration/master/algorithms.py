"""Co-simulation algorithms: in which order values are exchanged at a communication point.

An :class:`Algorithm` decides the *data exchange*; the
:class:`~orchestration.master.execution.Execution` performs it. At each communication point t_k
the execution runs the algorithm's list of :class:`~orchestration.master.network.Transfer` s
(read these outputs of instance A, set these inputs of instance B, ...), then steps every FMU
from t_k to t_k + h. The transfers are asked for once, in
:meth:`Algorithm.setup`, and compiled by the execution into batched FMI calls, so the hot loop
does no graph work.

Two algorithms are provided:

* :class:`GaussSeidel` (``"ordered"``, the default; ``"gauss-seidel"`` is an alias): outputs are read and inputs set in the order of the
  direct-feedthrough graph, so a value crosses any chain of feedthrough FMUs within the same
  communication point (no artificial delay). A cycle of direct feedthrough (an algebraic loop)
  is scheduled as a :class:`~orchestration.master.loops.Loop` and solved by iteration at each
  communication point; ``GaussSeidel(loops=False)`` refuses it with
  :class:`~orchestration.master.errors.AlgebraicLoopError` in ``setup`` instead.
* :class:`Jacobi`: every output is read before any input is set, so each connection adds one
  communication step of delay, whatever the graph. Initialization is Gauss-Seidel's (loops
  solved), so every input starts consistent.

The direct-feedthrough graph is the :class:`~orchestration.master.network.Network`'s.
"""

from __future__ import annotations

from typing import Protocol, Sequence, runtime_checkable

from .errors import AlgebraicLoopError
from .loops import Loop
from .network import Network, Transfer
from .refs import VariableRef

__all__ = ["Algorithm", "GaussSeidel", "Jacobi", "ALGORITHMS", "ALIASES", "make_algorithm", "dependency_schedule",
           "jacobi_schedule"]

def dependency_schedule(network: Network, initial: bool = False, loops: bool = True) -> list[Transfer | Loop]:
    """Order the exchange along the direct-feedthrough graph, in as few batches as possible.

    The graph has a node per read variable ("get") and per connected input ("set"), an edge
    from each output to the inputs it drives, and an edge from an input to each output of its
    instance that depends on it directly. It is sorted topologically; ready reads are done
    first (one batch per instance; a variable that no input waits for joins its instance's
    later read, if there is one), then the inputs of one instance whose inputs are all ready
    (or, if none is complete, the largest ready group), and so on. Reading an instance's
    feedthrough outputs *after* setting its inputs is what makes the new inputs visible
    downstream within the same communication point. When nothing is ready, what blocks is a cycle:
    the strongly connected part that waits for nothing else becomes one :class:`~.loops.Loop`
    (solved by iteration at run time), and the sort goes on after it.

    Parameters
    ----------
    network : Network
    initial : bool, optional
        Use the initialization-mode dependencies (InitialUnknowns).
    loops : bool, optional
        Schedule cycles as loops (default); if False, a cycle raises.

    Returns
    -------
    list of Transfer and Loop

    Raises
    ------
    AlgebraicLoopError
        If the graph has a cycle and ``loops`` is False; the error lists the cycle's variables.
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
    schedule: list[Transfer | Loop] = []
    done = 0

    def release(members) -> None:
        nonlocal done
        inside = set(members)
        for i in members:
            ready.discard(i)
            indegree[i] = -1   # done (a loop's members still count the edges among them)
            kind, ref = nodes[i]
            pending[kind][ref.instance] -= 1
            for j in succ[i]:
                if j not in inside:
                    indegree[j] -= 1
                    if indegree[j] == 0:
                        ready.add(j)
        done += len(members)

    def transfer(kind: str, instance: str, members) -> Transfer:
        return Transfer(kind, instance, tuple(nodes[i][1].name for i in sorted(members)))

    def emit(kind: str, instance: str, members: list[int]) -> None:
        schedule.append(transfer(kind, instance, members))
        release(members)

    def emit_loop(members: list[int]) -> None:
        """Schedule a strongly connected part: sort it, tearing an input (cutting the edge from its
        source) whenever what is left is a cycle."""
        left = set(members)
        waiting = {i: sum(p in left for p in pred[i]) for i in members}
        torn: list[int] = []
        sequence: list[int] = []
        while left:
            free = [i for i in left if waiting[i] == 0]
            if not free:
                cycle = _first_cycle(left, succ, pred)
                tear = min((i for i in cycle if nodes[i][0] == "set"), key=lambda i: (order[nodes[i][1].instance], i))
                torn.append(tear)
                free = [tear]
            node = min(free, key=lambda i: (i not in torn, order[nodes[i][1].instance], i))
            left.discard(node)
            sequence.append(node)
            for j in succ[node]:
                if j in left:
                    waiting[j] -= 1
        batches: list[tuple[str, str, list[int]]] = []
        for i in sequence:   # consecutive nodes of one kind and instance make one batch
            kind, ref = nodes[i]
            if batches and batches[-1][:2] == (kind, ref.instance):
                batches[-1][2].append(i)
            else:
                batches.append((kind, ref.instance, [i]))
        cycle = _find_cycle(set(members), pred, nodes)
        schedule.append(Loop(tuple(cycle), tuple(nodes[i][1] for i in torn),
                             tuple(transfer(kind, name, batch) for kind, name, batch in batches)))
        release(members)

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
            blocked = {i for i in range(len(nodes)) if indegree[i] > 0}
            if not (blocked and loops):
                break
            emit_loop(_first_cycle(blocked, succ, pred))
            continue
        complete = [k for k in sets if len(groups[k]) == pending["set"][k[1]]]
        key = complete[0] if complete else max(sets, key=lambda k: len(groups[k]))
        emit("set", key[1], groups[key])

    for kind, name in sorted({(nodes[i][0], nodes[i][1].instance) for i in ready}, key=lambda k: order[k[1]]):
        emit(kind, name, [i for i in ready if nodes[i][1].instance == name and nodes[i][0] == kind])
    if done < len(nodes):
        remaining = {i for i in range(len(nodes)) if indegree[i] > 0}
        raise AlgebraicLoopError(_find_cycle(remaining, pred, nodes), "initialization" if initial else "")
    return schedule


def _first_cycle(blocked: set[int], succ: list[list[int]], pred: list[list[int]]) -> list[int]:
    """The strongly connected part of the ``blocked`` nodes that waits for no other blocked node
    (Tarjan's algorithm, iterative), lowest node first: a cycle, since none of it is ready."""
    index: dict[int, int] = {}
    low: dict[int, int] = {}
    stack: list[int] = []
    on_stack: set[int] = set()
    components: list[list[int]] = []
    for root in sorted(blocked):
        if root in index:
            continue
        work = [(root, iter(succ[root]))]
        index[root] = low[root] = len(index)
        stack.append(root)
        on_stack.add(root)
        while work:
            node, children = work[-1]
            for child in children:
                if child not in blocked:
                    continue
                if child not in index:
                    index[child] = low[child] = len(index)
                    stack.append(child)
                    on_stack.add(child)
                    work.append((child, iter(succ[child])))
                    break
                if child in on_stack:
                    low[node] = min(low[node], index[child])
            else:
                work.pop()
                if work:
                    parent = work[-1][0]
                    low[parent] = min(low[parent], low[node])
                if low[node] == index[node]:
                    component = []
                    while True:
                        member = stack.pop()
                        on_stack.discard(member)
                        component.append(member)
                        if member == node:
                            break
                    components.append(component)
    for component in sorted(components, key=min):
        inside = set(component)
        if all(p in inside or p not in blocked for i in component for p in pred[i]):
            return component
    raise AssertionError("a blocked graph without a cycle")  # pragma: no cover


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

    def initialization_transfers(self) -> Sequence[Transfer | Loop]:
        """Transfers (and loops) done once in initialization mode (initial outputs to inputs)."""

    def communication_transfers(self) -> Sequence[Transfer | Loop]:
        """Transfers (and loops) done at every communication point, before the FMUs step."""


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
    """Exchange in direct-feedthrough order: no delay along feedthrough chains (named
    ``"ordered"``; ``"gauss-seidel"`` is its old name, an alias).

    Every FMU steps from values of t_k: this is not the sequential scheme that other masters
    call Gauss-Seidel (one FMU stepped to t_{k+1}, its new outputs fed to the next before that
    one steps); docs/master.md, "The two algorithms".

    Parameters
    ----------
    loops : bool, optional
        Solve algebraic loops (cycles of direct feedthrough) by iteration (default); if False,
        a loop raises :class:`~orchestration.master.errors.AlgebraicLoopError` in :meth:`setup`.
    """

    name = "ordered"

    def __init__(self, loops: bool = True):
        self.loops = loops

    def setup(self, network: Network) -> None:
        self._step = dependency_schedule(network, loops=self.loops)
        self._initial = dependency_schedule(network, initial=True, loops=self.loops)

    def __repr__(self) -> str:
        return f"GaussSeidel(loops={self.loops})"


class Jacobi(_Scheduled):
    """Read all outputs at t_k, then set all inputs: one step of delay per connection.

    Initialization still propagates the initial outputs in dependency order, solving any
    loop, so all inputs start consistent.
    """

    name = "jacobi"

    def setup(self, network: Network) -> None:
        self._initial = dependency_schedule(network, initial=True)
        self._step = jacobi_schedule(network)


ALGORITHMS = {"ordered": GaussSeidel, "jacobi": Jacobi}
#: Old names of the algorithms -> their names.
ALIASES = {"gauss-seidel": "ordered"}


def make_algorithm(algorithm: str | Algorithm) -> Algorithm:
    """An algorithm instance from a name (``"ordered"``, ``"jacobi"``, or the alias
    ``"gauss-seidel"`` of ``"ordered"``) or an instance."""
    if isinstance(algorithm, str):
        name = algorithm.lower()
        try:
            return ALGORITHMS[ALIASES.get(name, name)]()
        except KeyError:
            raise ValueError(
                f"unknown algorithm {algorithm!r}; choose one of {', '.join(ALGORITHMS)}"
            ) from None
    if not isinstance(algorithm, Algorithm):
        raise TypeError(f"{algorithm!r} does not implement the Algorithm protocol")
    return algorithm
