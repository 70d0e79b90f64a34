"""The controls interface, open-loop schedules and constant inputs."""

import abc
from typing import Any

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .._checks import concrete
from .._custom_types import Array, Scalar


class AbstractControls(eqx.Module):
    """Inputs as a function of time and state: ``controls(t, state) -> inputs``.

    Subclasses implement ``__call__``. Those whose inputs are continuous but
    have kinks (a slope that jumps) at known times say so in ``breakpoints``:
    ``jaxaero.simulate``'s default step-size controller then ends steps on
    them (``diffrax.PIDController(step_ts=breakpoints)``), which keeps the
    error control from stumbling over the kinks. Inputs that jump in *value*
    need ``jump_ts`` in a ``stepsize_controller`` of your own instead.
    """

    @abc.abstractmethod
    def __call__(self, t: Scalar, state) -> Any:
        """The inputs (e.g. ``PointMassInputs``, ``SixDofInputs``) at time ``t``, s, and ``state``.

        **Arguments:**

        - ``t``: time, s.
        - ``state``: the model's state at ``t`` (ignored by open-loop controls).

        **Returns:** the inputs pytree the model expects.
        """

    # The one concrete member meant to be overridden (as diffrax's
    # ``AbstractTerm.is_vf_expensive``): most controls have no breakpoints, and a
    # subclass that has some states them here.
    @property
    def breakpoints(self) -> Array | None:
        """Times, s (shape (n,)), at which the inputs' slope may jump; ``None`` if none."""
        return None


def _breakpoints_of(controls) -> Array | None:
    """``controls.breakpoints`` of an ``AbstractControls``; ``None`` for a plain callable."""
    return controls.breakpoints if isinstance(controls, AbstractControls) else None


class Schedule(AbstractControls):
    """Piecewise-linear inputs in time.

    **Arguments:**

    - ``times``: breakpoints, s, shape (n,), strictly increasing.
    - ``values``: an inputs pytree (e.g. ``PointMassInputs``) whose leaves have
      shape (n,) (one value per breakpoint) or () (constant).

    Calling ``schedule(t, state)`` interpolates linearly (the state is
    ignored); before the first and after the last breakpoint the end values
    are held. ``breakpoints`` are the ``times``.

    Example::

        Schedule([0.0, 1.0, 5.0, 6.0],
                 PointMassInputs(alpha=[0.02, 0.2, 0.2, 0.02], throttle=1.0))
    """

    times: Array
    values: object

    def __init__(self, times, values):
        times = jnp.asarray(times, dtype=float)
        if times.ndim != 1 or times.shape[0] < 1:
            raise ValueError(
                f"Schedule: times must be a 1-D array of breakpoints; got {times.shape}."
            )
        t = concrete(times)
        if t is not None and not np.all(np.isfinite(t)):
            raise ValueError(f"Schedule: times must be finite breakpoints (s); got {t.tolist()}.")
        if t is not None and np.any(np.diff(t) <= 0):
            raise ValueError("Schedule: times must be strictly increasing.")
        n = times.shape[0]

        def check(leaf):
            leaf = jnp.asarray(leaf, dtype=float)
            if leaf.shape not in ((), (n,)):
                raise ValueError(
                    f"Schedule: each input needs {n} values (one per breakpoint) or a single "
                    f"constant; got shape {leaf.shape}."
                )
            v = concrete(leaf)
            if v is not None and not np.all(np.isfinite(v)):
                raise ValueError(f"Schedule: the input values must be finite; got {v.tolist()}.")
            return leaf

        self.times = times
        self.values = jax.tree.map(check, values)

    def __call__(self, t: Scalar, state=None):
        t = jnp.asarray(t)
        dtype = t.dtype if jnp.issubdtype(t.dtype, jnp.floating) else self.times.dtype
        times = self.times.astype(dtype)

        def interp(v):
            v = v.astype(dtype)
            if v.ndim == 0:
                return v
            return jnp.interp(t, times, v)

        # Inputs come out in the precision of t (the solver's), so a float32 flight stays
        # float32 even when the schedule was built under x64.
        return jax.tree.map(interp, self.values)

    @property
    def breakpoints(self) -> Array:
        """The schedule's ``times``, s."""
        return self.times


class ConstantInputs(AbstractControls):
    """Constant inputs: ``ConstantInputs(PointMassInputs(alpha=0.1, throttle=0.8))`` (no
    breakpoints). (``controls.Constant``: its old, deprecated name.)"""

    inputs: object

    def __call__(self, t: Scalar, state=None):
        return self.inputs
