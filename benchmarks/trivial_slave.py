"""The floor of the FMU call path: an adapter FMU that computes nothing (bench_cosim.py builds it).

Four Real inputs, eight Real outputs that copy nothing; doStep does no work. Its call costs are
what any FMU of this architecture (pythonfmu, the adapter base, the shim) pays per call.
"""
from fmus.runtime import INPUT, OUTPUT, REAL, AdapterSlave, vector


class TrivialSlave(AdapterSlave):
    """Does nothing, as fast as the call path allows."""

    description = "An FMU that computes nothing: the call-path floor of bench_cosim.py"
    variables = (
        *vector("u", 4, REAL, INPUT, unit="1", start=0.0, description="input {i}"),
        *vector("y", 8, REAL, OUTPUT, unit="1", depends_on=(), description="output {i}"),
    )

    def setup_model(self):
        pass

    def compute_outputs(self):
        pass

    def advance(self, t, h):
        pass

    def get_model_state(self):
        return None

    def set_model_state(self, state):
        pass
