"""DualArmPlant: the robot arms and the load as an FMI 2.0 and 3.0 co-simulation FMU.

A thin adapter over :class:`plant.model.DualArmModel` (docs/model.md). The plant's
outputs are its state and functions of time: none depends directly on an input. With the
compiled plant (plant/native.c) the state lives in its C model, and the FMU's entry point takes
the steps itself (``offer_native``).
"""
from plant.dynamics import ForceSolveError
from plant import native
from plant.model import DualArmModel, NonFiniteStateError, PlantOutputs, PlantState
from plant.parameters import PlantParameters

from fmus.runtime import (BOOLEAN, INPUT, OUTPUT, REAL, AdapterSlave, CModel, PackedState, Variable,
                          parameter_variables, read_parameters, vector)

_PARAMETERS = {
    "m": ("kg", "mass of link {i}"),
    "I": ("kg.m2", "moment of inertia of link {i} about its centre of mass"),
    "L": ("m", "length of link {i}"),
    "k": ("m", "distance of the centre of mass of link {i} from its joint"),
    "b": ("N.m.s/rad", "viscous friction of joint {i}"),
    "mu": ("1", "coefficient of dry friction between the tips and the load"),
    "d1": ("m", "width of the load"),
    "d2": ("m", "distance between the arm bases"),
    "g": ("m/s2", "gravitational acceleration (along -z; enters the grip forces only)"),
    "load_mass_initial": ("kg", "load mass before the change"),
    "load_mass_final": ("kg", "load mass after the change"),
    "load_mass_change_time": ("s", "time of the sudden load change"),
    "noise_std": ("N.m", "standard deviation of the joint noise torque (0 switches it off)"),
    "noise_period": ("s", "hold interval of the joint noise torque"),
    "noise_seed": (None, "key of the noise stream (Philox4x64-10, docs/model.md)"),
    "theta_start": ("rad", "initial angle of joint {i}"),
    "omega_start": ("rad/s", "initial rate of joint {i}"),
    "load_start_x": ("m", "x of the load centre before it is gripped"),
    "load_start_y": ("m", "y of the load centre before it is gripped"),
    "max_substep": ("s", "largest RK4 substep inside a communication step"),
}

_OUTPUTS = (
    *vector("theta", 4, REAL, OUTPUT, unit="rad", depends_on=(), description="angle of joint {i}"),
    *vector("omega", 4, REAL, OUTPUT, unit="rad/s", depends_on=(), description="rate of joint {i}"),
    *vector("F", 4, REAL, OUTPUT, unit="N", depends_on=(),
            description="interaction force {i} of (F1, Fs1y, F2, Fs2y) at the end of the last step"),
    Variable("load_mass", REAL, OUTPUT, unit="kg", depends_on=(), description="load mass m(t)"),
    *vector("Td", 4, REAL, OUTPUT, unit="N.m", depends_on=(), description="noise torque on joint {i}"),
    Variable("tip1_x", REAL, OUTPUT, unit="m", depends_on=(), description="x of the tip of arm 1"),
    Variable("tip1_y", REAL, OUTPUT, unit="m", depends_on=(), description="y of the tip of arm 1"),
    Variable("tip2_x", REAL, OUTPUT, unit="m", depends_on=(), description="x of the tip of arm 2"),
    Variable("tip2_y", REAL, OUTPUT, unit="m", depends_on=(), description="y of the tip of arm 2"),
    Variable("load_x", REAL, OUTPUT, unit="m", depends_on=(), description="x of the load centre"),
    Variable("load_y", REAL, OUTPUT, unit="m", depends_on=(), description="y of the load centre"),
    Variable("grasp_error", REAL, OUTPUT, unit="m", depends_on=(),
             description="|tip1 - tip2 - (d1, 0)| while the load is held, else 0"),
)


class DualArmPlant(AdapterSlave):
    """Two planar two-link arms carrying a load by friction (Bal et al., Eqs. 1-11)."""

    description = "Planar dual-arm robot carrying a load by friction grip, with joint noise (MIMO-FSMC paper)"
    author = "dualarm-fsmc"
    version = "0.1.0"
    discard_on = (ForceSolveError,)
    model_errors = (NonFiniteStateError,)
    parameter_class = PlantParameters
    c_model = CModel("plant/native.c", "plant", inputs=native.INPUTS.names(), outputs=native.OUTPUTS.names())
    variables = (
        *parameter_variables(PlantParameters(), _PARAMETERS),
        *vector("u", 4, REAL, INPUT, unit="N.m", start=0.0, description="torque of joint {i}"),
        Variable("grip", BOOLEAN, INPUT, start=False, description="the load is held"),
        *_OUTPUTS,
    )

    state = PackedState(PlantState)   # in the C model's struct, where the compiled step keeps it

    def setup_model(self):
        params = read_parameters(self, self.parameter_class)
        library = native.find()
        self.model = DualArmModel(params, native=library)
        self._native = None if library is None else library.plant(params)
        if self._native is not None:
            self._state = self._native.state
        self.state = self.model.initial_state()
        self._u = self.table.block(("u[1]", "u[2]", "u[3]", "u[4]"))
        self._grip = self.ref("grip")
        self._outputs = self.table.block(PlantOutputs.NAMES)
        if self._native is not None:
            self.offer_native(library.evaluate_address, library.shim_advance_address, self._native,
                              self._native.address)

    def compute_outputs(self):
        # the compiled plant evaluates its outputs (at initialization: the entry point's own
        # evaluation is for Step mode) as output_vector does, bit for bit; where it fails, the
        # Python path raises with its message
        if self._native is not None:
            code, outputs = self._native.evaluate(self.time)
            if code == 0:
                self.values.reals[self._outputs] = outputs
                return
        self.values.reals[self._outputs] = self.model.output_vector(self.time, self.state)

    def advance(self, t, h):
        u = self.values.reals[self._u]
        grip = bool(self.values.ints[self._grip])
        try:
            self.state = self.model.step(t, self.state, u, grip, h)
        except NonFiniteStateError as exc:
            # name the state and the inputs by their FMU variables (the library says x, u)
            raise NonFiniteStateError(
                f"the state (theta[1..4], omega[1..4]) became non-finite over the step from t={t!r} "
                f"to t={t + h!r} with u[1..4] = {tuple(u)!r}, grip = {grip}: {exc}") from exc

    def get_model_state(self):
        return self.state

    def set_model_state(self, state: PlantState):
        self.state = state
