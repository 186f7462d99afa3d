"""Plant parameters (docs/model.md; the paper's appendix i).

The field names are the DualArmPlant FMU's parameter names (docs/fmus.md), with
vector parameters (``m[i]``, ``theta_start[i]``, ...) as 4-tuples.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

from .validate import Rule, validate

#: The Real fields, in their order (all but noise_seed).
_REALS = ("m", "I", "L", "k", "b", "mu", "d1", "d2", "g", "load_mass_initial", "load_mass_final",
          "load_mass_change_time", "noise_std", "noise_period", "theta_start", "omega_start", "load_start_x",
          "load_start_y", "max_substep")


@dataclass(frozen=True)
class PlantParameters:
    """Physical parameters of the two arms, the load and the disturbance.

    Parameters
    ----------
    m, I, L, k, b : 4-tuples
        Link masses [kg], moments of inertia [kg m^2], lengths [m], centre-of-mass
        distances from the preceding joint [m] and viscous joint frictions
        [N m s/rad], joints 1..4 (1, 2 = arm 1; 3, 4 = arm 2).
    mu : float
        Coefficient of dry friction between the tips and the load.
    d1, d2 : float
        Load width and distance between the arm bases [m].
    g : float
        Gravitational acceleration [m/s^2] (along -z; it enters only the grip forces).
    load_mass_initial, load_mass_final, load_mass_change_time : float
        The load mass steps from the initial to the final value at the change time.
    noise_std, noise_period : float
        Standard deviation [N m] and hold interval [s] of the joint noise torque;
        ``noise_std = 0`` switches the noise off.
    noise_seed : int
        Key of the noise stream (:mod:`plant.noise`).
    theta_start, omega_start : 4-tuples
        Initial joint angles [rad] and rates [rad/s].
    load_start_x, load_start_y : float
        Where the load waits before it is gripped [m] (the transport start).
    max_substep : float
        Largest RK4 substep [s] the plant integrator takes inside a step.
    """

    m: tuple[float, ...] = (1.5, 1.5, 1.5, 1.5)
    I: tuple[float, ...] = (0.18, 0.18, 0.18, 0.18)
    L: tuple[float, ...] = (1.2, 1.2, 1.2, 1.2)
    k: tuple[float, ...] = (0.48, 0.48, 0.48, 0.48)
    b: tuple[float, ...] = (110.0, 110.0, 110.0, 110.0)
    mu: float = 0.35
    d1: float = 0.25
    d2: float = 1.2
    g: float = 9.81
    load_mass_initial: float = 1.0
    load_mass_final: float = 2.0
    load_mass_change_time: float = 3.0
    noise_std: float = 1.0
    noise_period: float = 1e-3
    noise_seed: int = 1
    theta_start: tuple[float, ...] = (0.0, 5 * math.pi / 6, math.pi, -5 * math.pi / 6)
    omega_start: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0)
    load_start_x: float = -0.4
    load_start_y: float = 1.4
    max_substep: float = 2.5e-4

    #: The checks, in order (:mod:`plant.validate`): every Real finite, then the bounds.
    RULES: ClassVar[tuple[Rule, ...]] = (
        *(Rule("finite", name) for name in _REALS),
        *(Rule("positive", name) for name in ("m", "I", "L", "k")),
        Rule("at_most", "k", "L"),
        Rule("non_negative", "b"),
        *(Rule("positive", name) for name in ("mu", "d1", "d2", "load_mass_initial", "load_mass_final",
                                              "noise_period", "max_substep")),
        Rule("non_negative", "g"),
        Rule("non_negative", "noise_std"),
        Rule("non_negative_integer", "noise_seed"),
    )

    def __post_init__(self) -> None:
        validate(self)

    def load_mass(self, t: float) -> float:
        """The load mass m(t) [kg] (docs/model.md, [choice] of Fig. 5a)."""
        return self.load_mass_final if t >= self.load_mass_change_time else self.load_mass_initial
