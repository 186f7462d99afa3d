"""Plant parameters (docs/model.md; the paper's appendix i).

The field names are the DualArmPlant FMU's parameter names (docs/fmus.md), with
vector parameters (``m[i]``, ``theta_start[i]``, ...) as 4-tuples.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from .validate import check_finite, check_on_links, check_positive, check_vector

_FOUR = 4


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
        Seed of ``numpy.random.default_rng`` for the noise stream.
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

    def __post_init__(self) -> None:
        for name in ("m", "I", "L", "k"):
            object.__setattr__(self, name, check_vector(name, getattr(self, name), _FOUR, positive=True))
        check_on_links("k", self.k, "L", self.L)
        object.__setattr__(self, "b", check_vector("b", self.b, _FOUR, nonnegative=True))
        for name in ("theta_start", "omega_start"):
            object.__setattr__(self, name, check_vector(name, getattr(self, name), _FOUR))
        for name in ("mu", "d1", "d2", "load_mass_initial", "load_mass_final",
                     "noise_period", "max_substep"):
            check_positive(name, getattr(self, name))
        for name in ("g", "noise_std"):
            check_positive(name, getattr(self, name), allow_zero=True)
        for name in ("load_mass_change_time", "load_start_x", "load_start_y"):
            check_finite(name, getattr(self, name))
        seed = self.noise_seed
        if isinstance(seed, bool) or not isinstance(seed, int) and not float(seed).is_integer() or seed < 0:
            raise ValueError(f"noise_seed must be a non-negative integer, got {seed!r}")
        object.__setattr__(self, "noise_seed", int(seed))

    def load_mass(self, t: float) -> float:
        """The load mass m(t) [kg] (docs/model.md, [choice] of Fig. 5a)."""
        return self.load_mass_final if t >= self.load_mass_change_time else self.load_mass_initial
