"""Sliding-mode control law with the estimated equivalent control (docs/model.md).

    sigma_i = lambda_i e_i + e_i'                                     (Eq. 17)
    u       = u_eq_hat + M_nom(th) diag(Gamma) sigma                  (Eq. 27)
    T u_eq_hat' + u_eq_hat = u                                        (Eq. 26)

Classical SMC uses fixed lambda_i, Gamma_i; MIMO-FSMC takes them from the fuzzy
unit per joint (section 7). ``M_nom`` is the mass matrix of the controller's own
nominal robot parameters (one :class:`plant.arm.TwoLinkArm` an arm). The filter comes
in two forms: continuous (for the monolithic continuous reference) and its exact
discretization under a zero-order hold (the sampled-data controller,
:mod:`controller.sampled`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar, Sequence

from plant.arm import TwoLinkArm
from plant.parameters import PlantParameters
from plant.validate import Rule, validate

from .fuzzy import FuzzyParameters, FuzzyUnit

_FUZZY_DEFAULTS = FuzzyParameters()
_PLANT_DEFAULTS = PlantParameters()


@dataclass(frozen=True)
class ControllerParameters:
    """Parameters of SMC and MIMO-FSMC; names are the controller FMU's (docs/fmus.md).

    Parameters
    ----------
    fuzzy : bool
        True: MIMO-FSMC (lambda, Gamma from the fuzzy unit); False: classical SMC.
    lambda_smc, Gamma_smc : float
        The fixed slope [1/s] and gain [1/s] of classical SMC (appendix iii: 1, 200).
    T_filter : float
        Time constant of the u_eq estimator [s] (appendix iii: 0.0011).
    SF_e, SF_de, lambda_centers, Gamma_centers :
        The fuzzy unit's scale factors and output membership centres (default: those of
        :class:`~controller.fuzzy.FuzzyParameters`).
    m_nom, I_nom, L_nom, k_nom : 4-tuples
        The nominal robot parameters of M_nom (default: the plant's, :class:`plant.parameters.PlantParameters`).
    """

    fuzzy: bool = True
    lambda_smc: float = 1.0
    Gamma_smc: float = 200.0
    T_filter: float = 0.0011
    SF_e: float = _FUZZY_DEFAULTS.SF_e
    SF_de: float = _FUZZY_DEFAULTS.SF_de
    lambda_centers: tuple[float, ...] = _FUZZY_DEFAULTS.lambda_centers
    Gamma_centers: tuple[float, ...] = _FUZZY_DEFAULTS.Gamma_centers
    m_nom: tuple[float, ...] = _PLANT_DEFAULTS.m
    I_nom: tuple[float, ...] = _PLANT_DEFAULTS.I
    L_nom: tuple[float, ...] = _PLANT_DEFAULTS.L
    k_nom: tuple[float, ...] = _PLANT_DEFAULTS.k

    #: The checks, in order (:mod:`plant.validate`): the law's, then the fuzzy unit's.
    RULES: ClassVar[tuple[Rule, ...]] = (
        *(Rule("finite", name) for name in ("lambda_smc", "Gamma_smc", "T_filter", "m_nom", "I_nom", "L_nom",
                                            "k_nom")),
        *(Rule("positive", name) for name in ("lambda_smc", "Gamma_smc", "T_filter", "m_nom", "I_nom", "L_nom",
                                              "k_nom")),
        Rule("at_most", "k_nom", "L_nom"),
        *FuzzyParameters.RULES,
    )

    def __post_init__(self) -> None:
        validate(self)

    def fuzzy_parameters(self) -> FuzzyParameters:
        return FuzzyParameters(SF_e=self.SF_e, SF_de=self.SF_de,
                               lambda_centers=self.lambda_centers, Gamma_centers=self.Gamma_centers)

@dataclass(frozen=True)
class ControlOutput:
    """The law's output at one instant (names as the controller FMU's outputs)."""

    u: tuple[float, ...]
    u_eq: tuple[float, ...]
    sigma: tuple[float, ...]
    lambda_: tuple[float, ...]
    Gamma: tuple[float, ...]
    e: tuple[float, ...]
    de: tuple[float, ...]
    V: tuple[float, float]

    def named(self, Vdot: Sequence[float]) -> dict:
        """The values under the MimoFsmcController FMU's output names (docs/fmus.md)."""
        out = {}
        for name, values in (("u", self.u), ("u_eq", self.u_eq), ("sigma", self.sigma),
                             ("lambda", self.lambda_), ("Gamma", self.Gamma), ("e", self.e),
                             ("V", self.V), ("Vdot", Vdot)):
            out.update({f"{name}[{i}]": v for i, v in enumerate(values, start=1)})
        return out


#: The order of :meth:`SlidingModeLaw.evaluate_flat`'s values (each name a 4-vector, V a 2-vector).
FLAT_ORDER = ("u", "u_eq", "sigma", "lambda", "Gamma", "e", "de", "V")


class SlidingModeLaw:
    """The memoryless part of the controller: (references, measurements, u_eq_hat) -> u.

    Parameters
    ----------
    params : ControllerParameters
    native : controller.native.NativeLibrary, optional
        The compiled law (:func:`controller.native.find`); without it the law runs in Python.
        Either gives the same numbers (bit for bit) and raises the same errors.
    """

    def __init__(self, params: ControllerParameters, native=None):
        self.params = params
        p = params
        self._arms = tuple(TwoLinkArm.from_links(p.m_nom[j:j + 2], p.I_nom[j:j + 2], p.L_nom[j:j + 2],
                                                 p.k_nom[j:j + 2]) for j in (0, 2))
        self._fuzzy = FuzzyUnit(params.fuzzy_parameters()) if params.fuzzy else None
        self.native = None if native is None else native.controller(params)
        self._native_evaluate = None if self.native is None else self.native.law

    def gains(self, e: Sequence[float], de: Sequence[float]):
        """(lambda, Gamma) per joint: from the fuzzy unit, or the fixed SMC values."""
        if self._fuzzy is not None:
            return self._fuzzy.evaluate_joints(e, de)
        p = self.params
        return (p.lambda_smc,) * 4, (p.Gamma_smc,) * 4

    def evaluate(self, theta_ref, omega_ref, theta, omega, u_eq_hat) -> ControlOutput:
        """The law's output; compiled where the law has its native twin, else (and wherever the
        compiled law declines: every error) :meth:`_evaluate_python`."""
        native = self._native_evaluate
        if native is not None:
            f = native(theta_ref, omega_ref, theta, omega, u_eq_hat)
            if f is not None:
                return ControlOutput(u=f[0:4], u_eq=f[4:8], sigma=f[8:12], lambda_=f[12:16],
                                     Gamma=f[16:20], e=f[20:24], de=f[24:28], V=f[28:30])
        return self._evaluate_python(theta_ref, omega_ref, theta, omega, u_eq_hat)

    def evaluate_flat(self, theta_ref, omega_ref, theta, omega, u_eq_hat) -> tuple[float, ...]:
        """:meth:`evaluate`'s values as one tuple of 30 floats, in the order of :data:`FLAT_ORDER`:
        u[4], u_eq[4], sigma[4], lambda[4], Gamma[4], e[4], de[4], V[2] (the hot path: no objects)."""
        native = self._native_evaluate
        if native is not None:
            f = native(theta_ref, omega_ref, theta, omega, u_eq_hat)
            if f is not None:
                return f
        o = self._evaluate_python(theta_ref, omega_ref, theta, omega, u_eq_hat)
        return (*o.u, *o.u_eq, *o.sigma, *o.lambda_, *o.Gamma, *o.e, *o.de, *o.V)

    def _evaluate_python(self, theta_ref, omega_ref, theta, omega, u_eq_hat) -> ControlOutput:
        """The readable law (the oracle of the compiled one), which raises the errors."""
        e = tuple(r - y for r, y in zip(theta_ref, theta))
        de = tuple(r - y for r, y in zip(omega_ref, omega))
        lam, gam = self.gains(e, de)
        sigma = tuple(l * ei + dei for l, ei, dei in zip(lam, e, de))        # Eq. 17
        s = [g * si for g, si in zip(gam, sigma)]                             # diag(Gamma) sigma
        u = list(u_eq_hat)
        for arm, i in zip(self._arms, (0, 2)):                                # Eq. 27, M_nom block by block
            m11, m12, m22 = arm.inertia(theta[i + 1])
            u[i] += m11 * s[i] + m12 * s[i + 1]
            u[i + 1] += m12 * s[i] + m22 * s[i + 1]
        V = (0.5 * (sigma[0] ** 2 + sigma[1] ** 2), 0.5 * (sigma[2] ** 2 + sigma[3] ** 2))  # Eq. 18 per arm
        if not all(map(math.isfinite, u)):   # a NaN or an infinity: name the inputs, never return it
            raise ValueError(f"non-finite control torque u={tuple(u)!r} from theta_ref={tuple(theta_ref)!r}, "
                             f"omega_ref={tuple(omega_ref)!r}, theta={tuple(theta)!r}, omega={tuple(omega)!r}, "
                             f"u_eq_hat={tuple(u_eq_hat)!r}")
        return ControlOutput(u=tuple(u), u_eq=tuple(u_eq_hat), sigma=sigma, lambda_=lam, Gamma=gam,
                             e=e, de=de, V=V)


def filter_step(u_eq_hat: Sequence[float], u: Sequence[float], h: float, T: float) -> tuple[float, ...]:
    """Exact discretization of Eq. 26 over a step h with u held: u + (u_eq_hat - u) exp(-h/T)."""
    decay = math.exp(-h / T)
    return tuple(ui + (qi - ui) * decay for qi, ui in zip(u_eq_hat, u))


def filter_rate(u_eq_hat: Sequence[float], u: Sequence[float], T: float) -> tuple[float, ...]:
    """Continuous Eq. 26: u_eq_hat' = (u - u_eq_hat) / T (= M_nom Gamma sigma / T)."""
    return tuple((ui - qi) / T for qi, ui in zip(u_eq_hat, u))
