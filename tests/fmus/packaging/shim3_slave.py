"""A tiny pythonfmu3 slave for tests/fmus/packaging/test_shim3.py, built with pythonfmu3's own builder.

Its values live in C arrays that it hands to the FMI 3.0 shim (``fmus_attach``, as the project's
:class:`~fmus.runtime.store.ValueStore` does), so the shim may answer getters and store free
inputs without Python; it reports errors through ``fmus_report_status`` and asks
``fmus_experiment`` for its start time. The shim is found through the FMU's binary, beside the
resources folder pythonfmu3 passes.

    u (Float64 input)  ->  y = 2 u (output), x += u h (output, the state), computed in do_step
    n (Int32 input), flag (Boolean input)  ->  nb = n + flag (Int32 output)
    fail (Int32 parameter): 1 makes do_step report fmi3Error; setting it below 0 reports fmi3Error
    t0 (Float64 output): the start time fmi3EnterInitializationMode was given
    gets (Int32 output): how many fmi3GetFloat64 calls reached Python
"""
import ctypes
import os

from pythonfmu3 import Boolean, Fmi3Causality, Fmi3Slave, Fmi3Variability, Float64, Int32

#: The bits and slots of fmus/runtime/store.py (the same in fmus/c/shim/values.h).
KIND_REAL, KIND_INTEGER, KIND_BOOLEAN, KIND_FREE_INPUT = 1, 2, 4, 8
FRESH, SETTABLE = 0, 1

#: name: (type, causality, variability, start, the shim's kind bits; 0: always Python)
VARIABLES = {
    "time": (Float64, Fmi3Causality.independent, Fmi3Variability.continuous, None, 0),
    "u": (Float64, Fmi3Causality.input, Fmi3Variability.continuous, 0.0, KIND_REAL | KIND_FREE_INPUT),
    "y": (Float64, Fmi3Causality.output, Fmi3Variability.continuous, None, KIND_REAL),
    "x": (Float64, Fmi3Causality.output, Fmi3Variability.continuous, None, KIND_REAL),
    "n": (Int32, Fmi3Causality.input, Fmi3Variability.discrete, 0, KIND_INTEGER | KIND_FREE_INPUT),
    "flag": (Boolean, Fmi3Causality.input, Fmi3Variability.discrete, False, KIND_BOOLEAN | KIND_FREE_INPUT),
    "nb": (Int32, Fmi3Causality.output, Fmi3Variability.discrete, None, KIND_INTEGER),
    "fail": (Int32, Fmi3Causality.parameter, Fmi3Variability.tunable, 0, 0),
    "t0": (Float64, Fmi3Causality.output, Fmi3Variability.discrete, None, KIND_REAL),
    "gets": (Int32, Fmi3Causality.output, Fmi3Variability.discrete, None, 0),
}
VR = {name: vr for vr, name in enumerate(VARIABLES)}


class Shim3Probe(Fmi3Slave):
    """The probe (see the module docstring)."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        n = len(VARIABLES)
        self.reals = (ctypes.c_double * n)()
        self.ints = (ctypes.c_int * n)()
        self.kinds = (ctypes.c_ubyte * n)(*(spec[4] for spec in VARIABLES.values()))
        self.control = (ctypes.c_int * 2)(0, 1)
        self.shim = self._find_shim()
        for name, (kind, causality, variability, start, _) in VARIABLES.items():
            vr = VR[name]
            array = self.reals if kind is Float64 else self.ints
            if start is not None:
                array[vr] = start
            getter = (lambda a=array, i=vr: bool(a[i])) if kind is Boolean else (lambda a=array, i=vr: a[i])
            setter = self._set_fail if name == "fail" else (lambda v, a=array, i=vr: a.__setitem__(i, v))
            self.register_variable(kind(name, causality=causality, variability=variability, start=start,
                                        getter=getter, setter=setter))
        if self.shim is not None:
            self.shim.fmus_attach(self.reals, self.ints, self.kinds, self.control, ctypes.c_size_t(n))

    def _find_shim(self):
        """The FMU's binary (the shim), or None (pythonfmu3's builder, a binary without it)."""
        if not self.resources:
            return None
        library = os.path.join(os.path.dirname(os.path.normpath(self.resources)), "binaries",
                               "x86_64-linux", f"{self.modelName}.so")
        try:
            shim = ctypes.CDLL(library)
            shim.fmus_report_status.argtypes = (ctypes.c_int,)
            shim.fmus_attach.restype = ctypes.c_int
            shim.fmus_experiment.restype = ctypes.c_int
        except (OSError, AttributeError):
            return None
        return shim

    def _report(self, status):
        if self.shim is not None:
            self.shim.fmus_report_status(status)

    def _set_fail(self, value):
        if value < 0:
            self.log(f"fail = {value}: must not be negative")
            self._report(3)
        else:
            self.ints[VR["fail"]] = value

    def _outputs(self):
        self.reals[VR["y"]] = 2.0 * self.reals[VR["u"]]
        self.ints[VR["nb"]] = self.ints[VR["n"]] + (1 if self.ints[VR["flag"]] else 0)
        self.control[FRESH] = 1

    def get_float64(self, vrs):
        self.ints[VR["gets"]] += 1
        return super().get_float64(vrs)

    def enter_initialization_mode(self):
        start = ctypes.c_double(-1.0)
        if self.shim is not None and self.shim.fmus_experiment(None, None, ctypes.byref(start), None, None):
            self.reals[VR["t0"]] = start.value
            self.reals[VR["time"]] = start.value

    def exit_initialization_mode(self):
        self._outputs()

    def do_step(self, current_time, step_size):
        if self.ints[VR["fail"]] == 1:
            self.log("do_step: fail = 1")
            self._report(3)
            return True
        self.reals[VR["x"]] += self.reals[VR["u"]] * step_size
        self.reals[VR["time"]] = current_time + step_size
        self._outputs()
        return True
