"""Tiny test slave: forward-Euler integrator x(t+h) = x(t) + h*u(t); no direct feedthrough."""

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real


class TinyIntegrator(Fmi2Slave):

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.x0 = 0.0
        self.u = 0.0
        self.x = None  # None until the first step: x reads as x0 in initialization mode
        self.register_variable(Real("x0", causality=Fmi2Causality.parameter,
                                    variability=Fmi2Variability.fixed))
        self.register_variable(Real("u", causality=Fmi2Causality.input))
        self.register_variable(Real("x", causality=Fmi2Causality.output,
                                    getter=lambda: self.x0 if self.x is None else self.x))

    def do_step(self, current_time, step_size):
        self.x = (self.x0 if self.x is None else self.x) + step_size * self.u
        return True

    def to_xml(self, model_options=dict()):
        from _structure import model_structure
        return model_structure(super().to_xml(model_options), {"x": []})
