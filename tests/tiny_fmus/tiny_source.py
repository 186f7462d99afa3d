"""Tiny test slave: a ramp source y = offset + slope * t, that can fail at a given time."""

import os
import signal

from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real, String
from pythonfmu.enums import Fmi2Status


class TinySource(Fmi2Slave):
    """Outputs y = offset + slope*t (Real), n = steps taken (Integer), flag = t >= flag_time
    (Boolean), label = "high" if flag else "low" (String).

    With fail_time >= 0 the step that would reach fail_time fails: fail_mode 0 raises
    (pythonfmu returns fmi2Fatal), 1 returns False (fmi2Discard); fail_time <= t0 fails in
    fmi2ExitInitializationMode instead. With interrupt_time >= 0 the step that reaches it
    sends SIGINT to the process, as a Ctrl-C pressed while the FMU computes.
    """

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.offset = 0.0
        self.slope = 1.0
        self.flag_time = 0.5
        self.fail_time = -1.0
        self.fail_mode = 0
        self.interrupt_time = -1.0
        self.t = 0.0
        self.n = 0
        for name in ("offset", "slope", "flag_time", "fail_time", "interrupt_time"):
            self.register_variable(Real(name, causality=Fmi2Causality.parameter,
                                        variability=Fmi2Variability.fixed))
        self.register_variable(Integer("fail_mode", causality=Fmi2Causality.parameter,
                                       variability=Fmi2Variability.fixed))
        self.register_variable(Real("y", causality=Fmi2Causality.output,
                                    getter=lambda: self.offset + self.slope * self.t))
        self.register_variable(Integer("n", causality=Fmi2Causality.output,
                                       variability=Fmi2Variability.discrete))
        self.register_variable(Boolean("flag", causality=Fmi2Causality.output,
                                       variability=Fmi2Variability.discrete,
                                       getter=lambda: self.t >= self.flag_time))
        self.register_variable(String("label", causality=Fmi2Causality.output,
                                      variability=Fmi2Variability.discrete,
                                      getter=lambda: "high" if self.t >= self.flag_time else "low"))

    def setup_experiment(self, start_time, stop_time, tolerance):
        self.t = start_time

    def exit_initialization_mode(self):
        if 0.0 <= self.fail_time <= self.t:
            self.log(f"tiny source fails to initialize at t={self.t}", Fmi2Status.error)
            raise RuntimeError("tiny source initialization failure")

    def do_step(self, current_time, step_size):
        if 0.0 <= self.fail_time <= current_time + step_size + 1e-12:
            self.log(f"tiny source fails at t={current_time}", Fmi2Status.error)
            if self.fail_mode == 0:
                raise RuntimeError(f"tiny source failure at t={current_time}")
            return False
        if 0.0 <= self.interrupt_time <= current_time + step_size + 1e-12:
            self.interrupt_time = -1.0
            os.kill(os.getpid(), signal.SIGINT)
        self.t = current_time + step_size
        self.n += 1
        return True

    def to_xml(self, model_options=dict()):
        from _structure import model_structure
        return model_structure(super().to_xml(model_options), {"y": [], "n": [], "flag": [], "label": []})
