"""DemoLag: a tiny FMU on the adapter base (fmus.runtime) for its tests (the library is demolib v1).

It has what the real FMUs have: Real, Integer and Boolean parameters, inputs and outputs, a
tunable vector parameter, direct feedthrough (y[i] = gain[i] * u), a state integrated in
doStep (x), a random generator in the model state, and a library exception mapped to
fmi2Discard.
"""
import demolib
from demolib import Lag, StepFailed

from fmus.runtime import BOOLEAN, INPUT, INTEGER, OUTPUT, PARAMETER, REAL, TUNABLE, AdapterSlave, Variable, vector


class DemoLag(AdapterSlave):
    """A first-order lag x' = k (u - x) with noise, and a feedthrough y = gain * u."""

    description = "Demo FMU of the adapter tests: a first-order lag with a feedthrough"
    author = "dualarm tests"
    version = "1"
    discard_on = (StepFailed,)
    variables = (
        Variable("k", REAL, PARAMETER, unit="1/s", start=2.0, description="rate of the lag"),
        Variable("x_start", REAL, PARAMETER, unit="m", start=0.5, description="x at the start"),
        Variable("noise_std", REAL, PARAMETER, unit="m", start=0.0, min=0.0,
                 description="noise intensity (m per square root of a second)"),
        Variable("u_max", REAL, PARAMETER, unit="m", start=1e6,
                 description="largest |u| the library steps with; beyond it the step is discarded"),
        Variable("seed", INTEGER, PARAMETER, start=1, min=0, max=1000, description="noise seed"),
        *vector("gain", 2, REAL, PARAMETER, variability=TUNABLE, unit="1", start=(1.0, -2.0),
                description="gain of the feedthrough y[{i}]"),
        Variable("u", REAL, INPUT, unit="m", start=0.0, description="the value x follows"),
        Variable("enable", BOOLEAN, INPUT, start=True, description="noise on"),
        Variable("x", REAL, OUTPUT, unit="m", depends_on=(), description="state of the lag"),
        *vector("y", 2, REAL, OUTPUT, unit="m", depends_on=("u",),
                description="feedthrough gain[{i}] * u"),
        Variable("enabled", BOOLEAN, OUTPUT, depends_on=("enable",), description="enable, read back"),
        Variable("steps", INTEGER, OUTPUT, depends_on=(), description="steps taken"),
        Variable("library_version", INTEGER, OUTPUT, depends_on=(),
                 description="VERSION of the embedded demolib"),
    )

    def setup_model(self):
        self.u_ref, self.enable_ref = self.ref("u"), self.ref("enable")  # for the hot paths
        self.lag = Lag(k=self.get("k"), x_start=self.get("x_start"), noise_std=self.get("noise_std"),
                       seed=self.get("seed"), u_max=self.get("u_max"))

    def compute_outputs(self):
        u = self.values[self.u_ref]
        self.set("x", self.lag.x)
        self.set_vector("y", [g * u for g in self.get_vector("gain")])
        self.set("enabled", self.values[self.enable_ref])
        self.set("steps", self.lag.steps)
        self.set("library_version", demolib.VERSION)

    def advance(self, t, h):
        self.lag.step(self.values[self.u_ref], h, self.values[self.enable_ref])

    def get_model_state(self):
        return self.lag.state()

    def set_model_state(self, state):
        self.lag.restore(state)

    def parameters_changed(self, names):
        pass  # the gains are read by compute_outputs, which runs next
