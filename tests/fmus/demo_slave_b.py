"""DemoCounter: a second demo FMU, embedding demolib v2 (same package name as DemoLag's)."""
import os

import demolib
import fmus.runtime.slave

from fmus.runtime import BOOLEAN, INTEGER, OUTPUT, PARAMETER, REAL, AdapterSlave, Variable


class DemoCounter(AdapterSlave):
    """Counts steps; shows its time and which copies of its packages it runs."""

    description = "Second demo FMU of the adapter tests: a counter"
    variables = (
        Variable("increment", INTEGER, PARAMETER, start=1, description="count added per step"),
        Variable("count", INTEGER, OUTPUT, depends_on=(), description="the count"),
        Variable("t", REAL, OUTPUT, unit="s", depends_on=(), description="the FMU's time"),
        Variable("library_version", INTEGER, OUTPUT, depends_on=(),
                 description="VERSION of the embedded demolib"),
        Variable("embedded", BOOLEAN, OUTPUT, depends_on=(),
                 description="fmus.runtime runs from this FMU's resources folder"),
    )

    def setup_model(self):
        self.counter = demolib.Counter(self.get("increment"))
        resources = os.path.realpath(self.resources)
        self.embedded = os.path.realpath(fmus.runtime.slave.__file__).startswith(resources + os.sep)

    def compute_outputs(self):
        self.set("count", self.counter.count)
        self.set("t", self.time)
        self.set("library_version", demolib.VERSION)
        self.set("embedded", self.embedded)

    def advance(self, t, h):
        self.counter.step()

    def get_model_state(self):
        return self.counter.count

    def set_model_state(self, state):
        self.counter.count = state
