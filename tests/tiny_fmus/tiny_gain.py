"""Tiny test slave: a gain y = sign * k * u (0 when not enabled), with direct feedthrough.

It also passes a String through: tag_out = tag (direct feedthrough)."""

from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real, String


class TinyGain(Fmi2Slave):
    """y is computed when read, so it reflects inputs set at the same communication point."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.k = 1.0
        self.u = 0.0
        self.sign = 1
        self.enable = True
        self.tag = ""
        self.register_variable(Real("k", causality=Fmi2Causality.parameter,
                                    variability=Fmi2Variability.tunable))
        self.register_variable(Real("u", causality=Fmi2Causality.input))
        self.register_variable(Integer("sign", causality=Fmi2Causality.input,
                                       variability=Fmi2Variability.discrete))
        self.register_variable(Boolean("enable", causality=Fmi2Causality.input,
                                       variability=Fmi2Variability.discrete))
        self.register_variable(Real("y", causality=Fmi2Causality.output,
                                    getter=lambda: self.sign * self.k * self.u if self.enable else 0.0))
        self.register_variable(String("tag", causality=Fmi2Causality.input,
                                      variability=Fmi2Variability.discrete))
        self.register_variable(String("tag_out", causality=Fmi2Causality.output,
                                      variability=Fmi2Variability.discrete, getter=lambda: self.tag))

    def do_step(self, current_time, step_size):
        return True

    def to_xml(self, model_options=dict()):
        from _structure import model_structure
        return model_structure(super().to_xml(model_options), {"y": ["u", "sign", "enable"], "tag_out": ["tag"]})
