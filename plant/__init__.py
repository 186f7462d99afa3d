"""The dual-arm robot with its load: parameters, kinematics, dynamics, noise, stepping.

Plain numpy/scipy; nothing here knows FMI.
"""
from .dynamics import ForceSolveError, accelerations, coriolis, inertia, interaction_forces, jacobian_transpose, kinetic_energy
from .model import DualArmModel, NonFiniteStateError, PlantOutputs, PlantSimulator, PlantState
from .noise import NoiseTorque
from .parameters import PlantParameters

__all__ = ["PlantParameters", "DualArmModel", "PlantOutputs", "NoiseTorque", "ForceSolveError",
           "NonFiniteStateError", "PlantSimulator", "PlantState", "inertia", "coriolis", "jacobian_transpose", "interaction_forces",
           "accelerations", "kinetic_energy"]
