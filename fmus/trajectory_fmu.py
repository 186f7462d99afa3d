"""LoadTrajectory: the reference trajectory with inverse kinematics as an FMI 2.0 and 3.0 FMU.

A thin adapter over :mod:`controller.trajectory` (docs/model.md). Its outputs are
functions of time: after a doStep they are the values at the new time. With the compiled
trajectory (controller/trajectory_native.c), the FMU's entry point takes the steps itself
(``offer_native``).
"""
from controller import trajectory_native
from controller.trajectory import Trajectory, TrajectoryParameters

from fmus.runtime import (BOOLEAN, OUTPUT, REAL, AdapterSlave, CModel, Variable, parameter_variables, read_parameters,
                          vector)

_PARAMETERS = {
    "tip1_start_x": ("m", "x of tip 1 at t = 0"), "tip1_start_y": ("m", "y of tip 1 at t = 0"),
    "tip2_start_x": ("m", "x of tip 2 at t = 0"), "tip2_start_y": ("m", "y of tip 2 at t = 0"),
    "tip1_final_x": ("m", "x of tip 1 at the end of the approach"),
    "tip1_final_y": ("m", "y of tip 1 at the end of the approach"),
    "tip2_final_x": ("m", "x of tip 2 at the end of the approach"),
    "tip2_final_y": ("m", "y of tip 2 at the end of the approach"),
    "circle_x": ("m", "x of the centre of the transport arc"),
    "circle_y": ("m", "y of the centre of the transport arc"),
    "circle_r": ("m", "radius of the transport arc"),
    "psi_start": ("rad", "angle on the arc at the start of the transport"),
    "psi_final": ("rad", "angle on the arc at the end of the transport"),
    "t_grasp": ("s", "end of the approach: the load is gripped"),
    "d1": ("m", "width of the load"),
    "d2": ("m", "distance between the arm bases"),
    "L": ("m", "length of link {i} (for the inverse kinematics)"),
}

_M_OUTPUTS = [(f"{name}_{axis}_ref", f"reference {axis} of {what}")
              for name, what in (("load", "the load centre"), ("tip1", "tip 1"), ("tip2", "tip 2"))
              for axis in ("x", "y")]
#: The FMU's names of the values of Trajectory.evaluate_flat (and of the C model, trajectory_native.VALUES).
_NAMES = {"theta": "theta_ref[{i}]", "omega": "omega_ref[{i}]", "load": "load_{axis}_ref", "tip1": "tip1_{axis}_ref",
          "tip2": "tip2_{axis}_ref", "grip": "grip"}
_VALUES = tuple(_NAMES[name].format(i=i, axis="xy"[i - 1] if count == 2 else "")
                for name, count in trajectory_native.VALUES.fields for i in range(1, count + 1))
_REALS = _VALUES[:-1]


class LoadTrajectory(AdapterSlave):
    """Approach and circular transport of the load; joint references by closed-form IK."""

    description = "Reference trajectory of a dual-arm load transport with closed-form inverse kinematics"
    author = "dualarm-fsmc"
    version = "0.1.0"
    parameter_class = TrajectoryParameters
    c_model = CModel("controller/trajectory_native.c", "trajectory", outputs=_VALUES, has_state=False)
    variables = (
        *parameter_variables(TrajectoryParameters(), _PARAMETERS),
        *vector("theta_ref", 4, REAL, OUTPUT, unit="rad", depends_on=(), description="reference angle of joint {i}"),
        *vector("omega_ref", 4, REAL, OUTPUT, unit="rad/s", depends_on=(), description="reference rate of joint {i}"),
        *(Variable(name, REAL, OUTPUT, unit="m", depends_on=(), description=text) for name, text in _M_OUTPUTS),
        Variable("grip", BOOLEAN, OUTPUT, depends_on=(), description="the load is to be held (t >= t_grasp)"),
    )

    def setup_model(self):
        params = read_parameters(self, self.parameter_class)
        library = trajectory_native.find()
        self.trajectory = Trajectory(params, native=library)
        self._reals = self.table.block(_REALS)
        self._grip = self.ref("grip")
        if library is not None:   # its entry point evaluates its own C model without Python
            model = library.trajectory(params)
            self.offer_native(library.evaluate_address, None, model, model.address)

    def compute_outputs(self):
        flat = self.trajectory.evaluate_flat(self.time)   # theta, omega, load, tip1, tip2, grip
        self.values.reals[self._reals] = flat[0:14]
        self.values.ints[self._grip] = flat[14]

    def advance(self, t, h):
        pass   # a function of time: compute_outputs evaluates it at the new time

    def get_model_state(self):
        return None

    def set_model_state(self, state):
        pass   # stateless: the base has rebuilt the trajectory from the restored parameters
