"""Tiny test slave whose exchange fails: y = u, but setting u above set_limit, or reading y while u
is above get_limit, raises (pythonfmu: the fmi2SetReal or fmi2GetReal fails)."""

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real


class TinyFlaky(Fmi2Slave):

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.u = 0.0
        self.set_limit = 1e300
        self.get_limit = 1e300
        for name in ("set_limit", "get_limit"):
            self.register_variable(Real(name, causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed))
        self.register_variable(Real("u", causality=Fmi2Causality.input, setter=self._set_u))
        self.register_variable(Real("y", causality=Fmi2Causality.output, getter=self._get_y))

    def _set_u(self, value):
        if value > self.set_limit:
            raise ValueError(f"tiny flaky refuses u={value} above set_limit={self.set_limit}")
        self.u = value

    def _get_y(self):
        if self.u > self.get_limit:
            raise ValueError(f"tiny flaky cannot give y with u={self.u} above get_limit={self.get_limit}")
        return self.u

    def do_step(self, current_time, step_size):
        return True

    def to_xml(self, model_options=dict()):
        from _structure import model_structure
        return model_structure(super().to_xml(model_options), {"y": ["u"]})
