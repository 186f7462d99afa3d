"""ShimProbe: an adapter FMU for the tests of the shim's C (test_shim.py): y = k u, and what the
environment of the process asks for when an instance is created or set up.

- ``SHIM_PROBE_DELAY``: seconds its creation sleeps (GIL released) after its values are attached,
  so that two instantiations on two threads overlap;
- ``SHIM_PROBE_OFFER``: ``"model"`` offers the shim a model in Python behind a C function pointer
  (y = k u), ``"input"`` or ``"output"`` the same with an input or output value reference far
  beyond the FMU's (a careless offer the shim must not use);
- ``SHIM_PROBE_REPORT``: a file the instance writes the Python it runs in into (sys.prefix and
  sys.executable, one a line);
- ``SHIM_PROBE_FAIL``: its creation raises (pythonfmu's instantiation then returns NULL).

``python_steps`` counts the steps Python took, ``native_calls`` the calls of the offered model.
"""
import ctypes
import os
import sys
import time

from fmus.runtime import INPUT, INTEGER, OUTPUT, PARAMETER, REAL, AdapterSlave, Variable

#: shim's NativeModel.evaluate
EVALUATE = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.c_double, ctypes.POINTER(ctypes.c_double),
                            ctypes.POINTER(ctypes.c_double))
#: A value reference no FMU of this size has.
FAR = 1 << 31


class ShimProbe(AdapterSlave):
    """y = k u, the steps Python took, the calls of the offered model."""

    description = "Test probe of the shim's C"
    variables = (
        Variable("k", REAL, PARAMETER, unit="1", start=2.0, description="the gain"),
        Variable("u", REAL, INPUT, unit="1", start=0.0, description="the input"),
        Variable("y", REAL, OUTPUT, unit="1", depends_on=("u",), description="k u"),
        Variable("python_steps", INTEGER, OUTPUT, depends_on=(), description="steps taken in Python"),
        Variable("native_calls", INTEGER, OUTPUT, depends_on=(), description="calls of the offered model"),
    )

    def __init__(self, **kwargs):
        if os.environ.get("SHIM_PROBE_FAIL"):
            raise RuntimeError("SHIM_PROBE_FAIL is set")
        super().__init__(**kwargs)
        report = os.environ.get("SHIM_PROBE_REPORT")
        if report:
            with open(report, "w", encoding="utf-8") as file:
                file.write(f"{sys.prefix}\n{sys.executable}\n")
        time.sleep(float(os.environ.get("SHIM_PROBE_DELAY", "0")))
        self._steps = 0

    def setup_model(self):
        offer = os.environ.get("SHIM_PROBE_OFFER")
        if offer:
            self._evaluate = EVALUATE(self._native_evaluate)   # kept: the shim holds its address
            self._memory = ctypes.c_double()
            inputs = [FAR if offer == "input" else self.ref("u")]
            outputs = [FAR if offer == "output" else self.ref("y"), 0xFFFFFFFF]
            self.values.offer(ctypes.cast(self._evaluate, ctypes.c_void_p).value, None, self._memory,
                              ctypes.addressof(self._memory), inputs, outputs, False, self.time_tolerance)

    def _native_evaluate(self, model, t, inputs, outputs):
        self.values.ints[self.ref("native_calls")] += 1
        outputs[0] = self.get("k") * inputs[0]
        outputs[1] = 0.0
        return 0

    def compute_outputs(self):
        self.set("y", self.get("k") * self.get("u"))
        self.set("python_steps", self._steps)

    def advance(self, t, h):
        self._steps += 1

    def get_model_state(self):
        return self._steps

    def set_model_state(self, state):
        self._steps = state
