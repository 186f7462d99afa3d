"""The standalone runtime's test adapters: the lag of lagmodel as an FMU of both runtimes.

Three adapters over the same C model (lagmodel/native.c), one for each way the layer steps a
model: TinyLag has a state and its outputs after a step (as the plant), TinyHeld has a state
and its outputs at the next read (as the controller: the law at t held over the step), TinySource
has no state (as the trajectory: its values at the new time). The Python side steps the C through
ctypes and offers nothing to the shim, so its pythonfmu FMU is the adapter base's behaviour
itself, the reference the differential tests hold the standalone FMU to.
"""
from lagmodel import LagDiverged, LagParameters
from lagmodel.native import Lag

from fmus.runtime import (BOOLEAN, INPUT, INTEGER, OUTPUT, PARAMETER, REAL, TUNABLE, AdapterSlave, CModel, Variable,
                          read_parameters, vector)

_INPUTS = ("u", "enable", "u_bias")
_VALUES = ("x", "y[1]", "y[2]", "enabled")

VARIABLES = (
    Variable("k", REAL, PARAMETER, unit="1/s", start=2.0, description="rate of the lag"),
    Variable("x_start", REAL, PARAMETER, unit="m", start=0.5, description="x at the start"),
    *vector("gain", 2, REAL, PARAMETER, variability=TUNABLE, unit="1", start=(1.0, -2.0),
            description="gain of y[{i}]"),
    *vector("offset", 2, REAL, PARAMETER, variability=TUNABLE, unit="m", start=(0.0, 0.0),
            description="offset of y[{i}], at most limit[{i}]"),
    *vector("limit", 2, REAL, PARAMETER, unit="m", start=(1.0, 1.0), description="largest offset of y[{i}]"),
    Variable("x_max", REAL, PARAMETER, unit="m", start=1e6, description="largest |x|: beyond, the step is discarded"),
    *vector("breakpoints", 3, REAL, PARAMETER, unit="s", start=(0.1, 0.2, 0.3), description="breakpoint {i}"),
    Variable("delay", INTEGER, PARAMETER, start=0, description="steps of delay (at most 5)"),
    Variable("noise", REAL, PARAMETER, unit="m", start=0.0, min=0.0, description="noise intensity"),
    Variable("seed", INTEGER, PARAMETER, start=1, min=0, max=1000, description="noise seed"),
    Variable("u", REAL, INPUT, unit="m", start=0.0, description="the value x follows"),
    Variable("enable", BOOLEAN, INPUT, start=True, description="x follows u"),
    Variable("u_bias", REAL, INPUT, unit="m", start=0.0, min=-10.0, max=10.0, description="added to u"),
    Variable("x", REAL, OUTPUT, unit="m", depends_on=(), description="state of the lag"),
    *vector("y", 2, REAL, OUTPUT, unit="m", depends_on=("u",), description="gain[{i}] u + offset[{i}]"),
    Variable("enabled", BOOLEAN, OUTPUT, depends_on=("enable",), description="enable, read back"),
)


class TinyLag(AdapterSlave):
    """A first-order lag with tunable feedthrough gains; its outputs are computed after a step."""

    description = "Test FMU of the standalone runtime: a first-order lag with a feedthrough"
    author = "dualarm tests"
    version = "1"
    discard_on = (LagDiverged,)
    parameter_class = LagParameters
    c_model = CModel("lagmodel/native.c", "lag", inputs=_INPUTS, outputs=_VALUES)
    variables = VARIABLES

    def _inputs(self) -> list[float]:
        return [float(self.get(name)) for name in _INPUTS]

    def setup_model(self):
        self.lag = Lag()
        self.lag.setup(read_parameters(self, self.parameter_class).flat(), False, self.time, self._inputs())

    def compute_outputs(self):
        x, y1, y2, enabled = self.lag.evaluate(self.time, self._inputs())
        self.set("x", x)
        self.set_vector("y", (y1, y2))
        self.set("enabled", enabled != 0.0)

    def advance(self, t, h):
        self.lag.advance(t, h, self._clock.after(h).time, self._inputs())

    def get_model_state(self):
        return self.lag.state()

    def set_model_state(self, state):
        self.lag.restore(state)

    def parameters_changed(self, names):
        self.lag.setup(read_parameters(self, self.parameter_class).flat(), True, self.time, self._inputs())


class TinyHeld(TinyLag):
    """The lag with its outputs at the next read: the values at t are evaluated (and so checked)
    before the step, as the controller's law is."""

    outputs_after_step = False
    variables = VARIABLES

    def advance(self, t, h):
        self.lag.evaluate(t, self._inputs())
        super().advance(t, h)


class TinySource(TinyLag):
    """The lag's feedthrough without its state: a function of the inputs, its values at the new time."""

    c_model = CModel("lagmodel/native.c", "lag", inputs=_INPUTS, outputs=_VALUES, has_state=False)
    variables = VARIABLES

    def advance(self, t, h):
        pass
