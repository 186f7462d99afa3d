"""The sampled-data controller: the library behind the MimoFsmcController FMU (docs/model.md).

At a communication point t_k, :meth:`SampledController.output` computes u_k from the inputs at
t_k and the filter state u_eq_hat_k (direct feedthrough); :meth:`SampledController.advance` then
moves the filter over [t_k, t_k + h] with u_k held, by the exact discretization of Eq. 26.
``Vdot`` is the backward difference of V between the last two communication points (0 at the
first one).

The controller keeps no clock and no state: both calls take the time and a
:class:`ControllerState`, and ``advance`` returns the next state.
"""
from __future__ import annotations

import math
from typing import NamedTuple

from .sliding_mode import ControllerParameters, ControlOutput, SlidingModeLaw, filter_step

__all__ = ["ControllerState", "SampledController"]


class ControllerState(NamedTuple):
    """What the controller carries from one communication point to the next (a value: advancing
    returns a new one).

    Attributes
    ----------
    u_eq_hat : 4-tuple
        The estimated equivalent control (the filter state) [N m].
    previous_V : 2-tuple or None
        V per arm at the previous communication point (None at the first).
    previous_time : float or None
        That point's time [s].
    """

    u_eq_hat: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0)
    previous_V: tuple[float, float] | None = None
    previous_time: float | None = None

    def pack(self) -> tuple[float, ...]:
        """The state as 8 floats: u_eq_hat, previous_V, previous_time, whether there is a
        previous point (1.0 or 0.0; the two before it are 0.0 if not). The order of the compiled
        controller's state (``native.c``)."""
        if self.previous_V is None:
            return (*self.u_eq_hat, 0.0, 0.0, 0.0, 0.0)
        return (*self.u_eq_hat, *self.previous_V, self.previous_time, 1.0)

    @classmethod
    def unpack(cls, values) -> "ControllerState":
        """The state of :meth:`pack`'s 8 floats."""
        u_eq_hat, previous_V, previous_time, has_previous = values[0:4], values[4:6], values[6], values[7]
        if not has_previous:
            return cls(tuple(u_eq_hat))
        return cls(tuple(u_eq_hat), tuple(previous_V), previous_time)


class SampledController:
    """The law of :class:`~controller.sliding_mode.SlidingModeLaw` with its filter, sampled.

    ``native`` (a :class:`controller.native.NativeLibrary`, or None for the Python path) is
    passed on to the law: the same numbers either way.
    """

    def __init__(self, params: ControllerParameters, native=None):
        self.params = params
        self.law = SlidingModeLaw(params, native)
        self._evaluate_flat = self.law.evaluate_flat

    def output(self, t: float, state: ControllerState, theta_ref, omega_ref, theta, omega
               ) -> tuple[ControlOutput, tuple[float, float]]:
        """(ControlOutput, Vdot) at time ``t`` from the inputs there."""
        out = self.law.evaluate(theta_ref, omega_ref, theta, omega, state.u_eq_hat)
        if state.previous_V is None or t <= state.previous_time:
            vdot = (0.0, 0.0)
        else:
            dt = t - state.previous_time
            vdot = tuple((v - pv) / dt for v, pv in zip(out.V, state.previous_V))
        return out, vdot

    def output_flat(self, t: float, state: ControllerState, theta_ref, omega_ref, theta, omega
                    ) -> tuple[tuple[float, ...], tuple[float, float]]:
        """:meth:`output` as (the law's 30 values, see
        :meth:`~controller.sliding_mode.SlidingModeLaw.evaluate_flat`, Vdot): the same numbers."""
        flat = self._evaluate_flat(theta_ref, omega_ref, theta, omega, state.u_eq_hat)
        previous_V = state.previous_V
        if previous_V is None or t <= state.previous_time:
            return flat, (0.0, 0.0)
        dt = t - state.previous_time
        return flat, ((flat[28] - previous_V[0]) / dt, (flat[29] - previous_V[1]) / dt)

    def advance_flat(self, t: float, state: ControllerState, flat: tuple[float, ...], h: float
                     ) -> ControllerState:
        """:meth:`advance` from :meth:`output_flat`'s values at t: the same state."""
        if not (h > 0.0 and math.isfinite(h)):
            raise ValueError(f"step size must be positive and finite, got {h!r} at t={t!r}")
        return ControllerState(filter_step(state.u_eq_hat, flat[0:4], h, self.params.T_filter), flat[28:30], t)

    def advance(self, t: float, state: ControllerState, out: ControlOutput, h: float) -> ControllerState:
        """The state at t + h: the filter moved over [t, t + h] with ``out.u`` (computed at t) held."""
        if not (h > 0.0 and math.isfinite(h)):
            raise ValueError(f"step size must be positive and finite, got {h!r} at t={t!r}")
        return ControllerState(filter_step(state.u_eq_hat, out.u, h, self.params.T_filter), out.V, t)
