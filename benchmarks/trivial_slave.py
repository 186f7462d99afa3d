"""The floor of the FMU call path: an adapter FMU that computes nothing (bench_cosim.py builds it).

Four Real inputs, eight Real outputs that are always 0; doStep does no work. Its call costs are
what any FMU of this architecture (pythonfmu, the adapter base, the shim) pays per call. Built
with its C twin (``nothing/native.c``) its entry point takes the steps itself, as the project's
FMUs do; built without it (``native=False``) every doStep enters Python.
"""
import ctypes

from nothing import native

from fmus.runtime import INPUT, OUTPUT, REAL, AdapterSlave, CModel, vector


class TrivialSlave(AdapterSlave):
    """Does nothing, as fast as the call path allows."""

    description = "An FMU that computes nothing: the call-path floor of bench_cosim.py"
    c_model = CModel("nothing/native.c", "nothing", outputs=tuple(f"y[{i}]" for i in range(1, 9)), has_state=False)
    variables = (
        *vector("u", 4, REAL, INPUT, unit="1", start=0.0, description="input {i}"),
        *vector("y", 8, REAL, OUTPUT, unit="1", depends_on=(), description="output {i}"),
    )

    def setup_model(self):
        evaluate = native.evaluate()
        if evaluate is not None:
            self._memory = ctypes.c_double()   # the model has none: an address to give
            self.offer_native(evaluate, None, self._memory, ctypes.addressof(self._memory))

    def compute_outputs(self):
        pass

    def advance(self, t, h):
        pass

    def get_model_state(self):
        return None

    def set_model_state(self, state):
        pass
