"""ServedProbe: an adapter FMU that counts the getter and setter calls that reach Python.

The shim serves getters while the outputs are fresh and stores free inputs itself
(fmus/runtime/store.py); the counters (Integer outputs, written at once) show which calls came
through to the Python slave.
"""
from fmus.runtime import INPUT, INTEGER, OUTPUT, REAL, AdapterSlave, Variable


class ServedProbe(AdapterSlave):
    """y = 2 u, and how many getReal and setReal calls entered Python."""

    description = "Test probe of the shim's getters and setters"
    variables = (
        Variable("u", REAL, INPUT, unit="1", start=0.0, description="the input"),
        Variable("y", REAL, OUTPUT, unit="1", depends_on=("u",), description="2 u"),
        Variable("python_gets", INTEGER, OUTPUT, depends_on=(), description="getReal calls in Python"),
        Variable("python_sets", INTEGER, OUTPUT, depends_on=(), description="setReal calls in Python"),
    )

    def _count(self, name: str) -> None:
        self.values.ints[self.ref(name)] += 1

    def get_real(self, vrs):
        self._count("python_gets")
        return super().get_real(vrs)

    def set_real(self, vrs, values):
        self._count("python_sets")
        return super().set_real(vrs, values)

    def setup_model(self):
        pass

    def compute_outputs(self):
        self.values.reals[self.ref("y")] = 2.0 * self.values.reals[self.ref("u")]

    def advance(self, t, h):
        pass

    def get_model_state(self):
        return None

    def set_model_state(self, state):
        pass
