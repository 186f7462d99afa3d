"""MimoFsmcController: MIMO-FSMC or classical SMC as an FMI 2.0 and 3.0 co-simulation FMU.

A thin adapter over :class:`controller.sampled.SampledController` (docs/model.md).
``u`` has direct feedthrough: at a communication point it is computed from the inputs set at
that point; doStep then advances the u_eq filter over the step with that u held. With the
compiled controller (controller/native.c) the state lives in its C model, and the FMU's entry
point computes the outputs and takes the steps itself (``offer_native``).
"""
from controller import native
from controller.sampled import ControllerState, SampledController
from controller.sliding_mode import ControllerParameters

from fmus.runtime import (FIXED, INPUT, OUTPUT, REAL, TUNABLE, AdapterSlave, CModel, PackedState,
                          parameter_variables, read_parameters, vector)

_PARAMETERS = {
    "fuzzy": (None, "true: MIMO-FSMC (lambda, Gamma from the fuzzy unit); false: classical SMC"),
    "lambda_smc": ("1/s", "sliding-surface slope of classical SMC"),
    "Gamma_smc": ("1/s", "control gain of classical SMC"),
    "T_filter": ("s", "time constant of the equivalent-control estimator (Eq. 26)"),
    "SF_e": ("1/rad", "scale factor of the error input of the fuzzy unit"),
    "SF_de": ("s/rad", "scale factor of the error-rate input of the fuzzy unit"),
    "lambda_centers": ("1/s", "centre {i} of the output membership functions VS..VB of lambda"),
    "Gamma_centers": ("1/s", "centre {i} of the output membership functions VS..VB of Gamma"),
    "m_nom": ("kg", "nominal mass of link {i} (for M_nom)"),
    "I_nom": ("kg.m2", "nominal moment of inertia of link {i}"),
    "L_nom": ("m", "nominal length of link {i}"),
    "k_nom": ("m", "nominal centre-of-mass distance of link {i}"),
}
# Every gain can be changed between steps: the law is rebuilt, the filter state kept.
_VARIABILITY = {name: TUNABLE for name in _PARAMETERS} | {"fuzzy": FIXED}


def _arm_inputs(i: int) -> tuple[str, ...]:
    """The inputs of both joints of joint i's arm (u of an arm depends on its two joints)."""
    first = 1 if i <= 2 else 3
    return tuple(f"{name}[{j}]" for j in (first, first + 1)
                 for name in ("theta_ref", "omega_ref", "theta", "omega"))


def _joint_inputs(i: int) -> tuple[str, ...]:
    return tuple(f"{name}[{i}]" for name in ("theta_ref", "omega_ref", "theta", "omega"))


#: The inputs in the order of SampledController.output_flat (and of the C model).
_INPUTS = native.INPUTS.names()
#: The C model's values: the law's (SlidingModeLaw.evaluate_flat: de is no output), then Vdot.
_VALUES = tuple(None if name.startswith("de[") else name for name in native.VALUES.names())


class MimoFsmcController(AdapterSlave):
    """Sliding-mode control with u_eq estimation; lambda, Gamma by a MIMO fuzzy unit or fixed."""

    description = "MIMO fuzzy sliding-mode controller (or classical SMC) of a planar dual-arm robot"
    author = "dualarm-fsmc"
    version = "0.1.0"
    # u is recomputed from the inputs the master sets at the next point; advance has already
    # evaluated the law (and so failed on anything non-finite) with the current inputs.
    outputs_after_step = False
    parameter_class = ControllerParameters
    c_model = CModel("controller/native.c", "controller", inputs=_INPUTS, outputs=_VALUES)
    variables = (
        *parameter_variables(ControllerParameters(), _PARAMETERS, _VARIABILITY),
        *vector("theta_ref", 4, REAL, INPUT, unit="rad", start=0.0, description="reference angle of joint {i}"),
        *vector("omega_ref", 4, REAL, INPUT, unit="rad/s", start=0.0, description="reference rate of joint {i}"),
        *vector("theta", 4, REAL, INPUT, unit="rad", start=0.0, description="measured angle of joint {i}"),
        *vector("omega", 4, REAL, INPUT, unit="rad/s", start=0.0, description="measured rate of joint {i}"),
        *vector("u", 4, REAL, OUTPUT, unit="N.m", depends_on=_arm_inputs,
                description="control torque of joint {i} (Eq. 27)"),
        *vector("u_eq", 4, REAL, OUTPUT, unit="N.m", depends_on=(),
                description="estimated equivalent control of joint {i} (Eq. 26 filter state)"),
        *vector("sigma", 4, REAL, OUTPUT, unit="rad/s", depends_on=_joint_inputs,
                description="sliding function lambda e + de of joint {i} (Eq. 17)"),
        *vector("lambda", 4, REAL, OUTPUT, unit="1/s", depends_on=_joint_inputs,
                description="sliding-surface slope of joint {i}"),
        *vector("Gamma", 4, REAL, OUTPUT, unit="1/s", depends_on=_joint_inputs,
                description="control gain of joint {i}"),
        *vector("e", 4, REAL, OUTPUT, unit="rad", depends_on=("theta_ref[{i}]", "theta[{i}]"),
                description="tracking error theta_ref - theta of joint {i}"),
        *vector("V", 2, REAL, OUTPUT, unit="rad2/s2", depends_on=lambda j: _arm_inputs(2 * j - 1),
                description="Lyapunov function (sigma^T sigma)/2 of arm {i} (Eq. 18)"),
        *vector("Vdot", 2, REAL, OUTPUT, unit="rad2/s3", depends_on=lambda j: _arm_inputs(2 * j - 1),
                description="rate of V of arm {i}, backward difference over the last step"),
    )

    state = PackedState(ControllerState)   # in the C model's struct, where the compiled step keeps it

    def setup_model(self):
        self._inputs = self.table.block(_INPUTS)
        self._outputs = self.table.block([f"{v}[{i}]" for v in ("u", "u_eq", "sigma", "lambda", "Gamma", "e")
                                          for i in range(1, 5)] + ["V[1]", "V[2]", "Vdot[1]", "Vdot[2]"])
        self._model = None
        self._build_law()
        self.state = ControllerState()

    def _build_law(self):
        """The law from the parameter values; the compiled model (built, or rebuilt keeping its
        state) offered to the entry point."""
        self._last = None   # (time, inputs, the law's values, Vdot) of the last evaluation
        params = read_parameters(self, self.parameter_class)
        library = native.find()
        self.ctl = SampledController(params, native=library)
        if library is None:
            return
        if self._model is None:
            self._model = library.controller(params)
            self._state = self._model.state
        else:
            self._model.setup(params, keep_state=True)
        self.offer_native(library.evaluate_address, library.advance_address, self._model, self._model.address)

    def _law(self):
        """The law's values (:meth:`SampledController.output_flat`) for the inputs at the current
        time (reused if nothing changed)."""
        inputs = self.values.reals[self._inputs]
        last = self._last
        if last is not None and last[0] == self.time and last[1] == inputs:
            return last[2], last[3]
        flat, vdot = self.ctl.output_flat(self.time, self.state, inputs[0:4], inputs[4:8], inputs[8:12],
                                          inputs[12:16])
        self._last = (self.time, inputs, flat, vdot)
        return flat, vdot

    def compute_outputs(self):
        flat, vdot = self._law()
        self.values.reals[self._outputs] = (*flat[0:24], *flat[28:30], *vdot)   # all but de

    def advance(self, t, h):
        flat, _ = self._law()   # t is self.time: the base steps from its own time
        self.state = self.ctl.advance_flat(t, self.state, flat, h)
        self._last = None

    def get_model_state(self):
        return self.state

    def set_model_state(self, state: ControllerState):
        self.state = state
        self._last = None

    def parameters_changed(self, names):
        self._build_law()   # the filter state and the time are kept
