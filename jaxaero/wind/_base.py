"""The wind-field interface, sums of fields, constant wind and user functions.

A wind field is a pure, differentiable (C¹) function of navigation-frame
position and time returning the velocity of the air relative to the Earth in
navigation-frame NED components (DESIGN.md §3)::

    v_wind_n = field(position_n, t)      # (3,), (), -> (3,) m/s

Its gradient and time partial come from ``jax.jacfwd`` / ``jax.jvp`` of this
one function (see ``kinematics``). A field may override ``value_and_jacobian``
(gradient and time partial) or ``rate_and_rotation`` (what the 6-DoF models use:
the rate along a path and the air's rotation) with a closed form of exactly
those derivatives when that is cheaper (``FourierModes`` overrides both); sums
combine their terms' forms.
"""

import abc
from collections.abc import Callable
from typing import Any

import equinox as eqx
import jax
import jax.numpy as jnp

from .._custom_types import Array, Mat3, Scalar, Vec3, VecLike
from .._deprecation import deprecated
from .._frames import matvec3


def half_curl(gradient: Mat3) -> Vec3:
    """``½ curl V`` from the gradient matrix ``G[i, j] = ∂V_i/∂x_j``."""
    return 0.5 * jnp.stack(
        [
            gradient[2, 1] - gradient[1, 2],
            gradient[0, 2] - gradient[2, 0],
            gradient[1, 0] - gradient[0, 1],
        ]
    )


class AbstractWindField(eqx.Module):
    """Base class of all wind fields.

    Subclasses implement ``__call__(position_n, t)`` for a *single* point
    (shape ``(3,)``) and time (scalar), returning the wind in navigation-frame
    NED components (m/s). Parameters are array fields, so fields can be
    stacked (``jaxaero.wind.stack``) and vmapped over, and differentiated.
    Fields add with ``+``.
    """

    @abc.abstractmethod
    def __call__(self, position_n: Vec3, t: Scalar) -> Vec3:
        """Wind (m/s, NED, navigation frame) at ``position_n`` (m, NED) and time ``t`` (s)."""

    def value_and_jacobian(self, position_n: Vec3, t: Scalar) -> tuple[Vec3, Mat3, Vec3]:
        """The wind, its gradient ``G[i, j] = ∂V_i/∂r_j`` (1/s) and ``∂V/∂t`` (m/s²) at one point.

        The default is ``self(position_n, t)`` and ``jax.jacfwd(self, argnums=(0, 1))``;
        subclasses may override it with a cheaper closed form of the same derivatives.

        **Returns:** ``(wind_n, gradient_n, partial_t_n)``, shapes (3,), (3, 3), (3,).
        """
        gradient, partial_t = jax.jacfwd(self, argnums=(0, 1))(position_n, t)
        return self(position_n, t), gradient, partial_t

    def rate_and_rotation(self, position_n: Vec3, t: Scalar, velocity_n: Vec3) -> tuple[Vec3, Vec3]:
        """The wind's rate of change along a path and the air's rotation at one point.

        **Arguments:** ``position_n`` (m), ``t`` (s) and the path's velocity ``velocity_n``
        (m/s), navigation-frame NED components.

        **Returns:** ``(rate_n, rotation_n)``: ``∂V/∂t + (∂V/∂r) velocity_n`` (m/s²) and
        ``½ curl V`` (rad/s). The default forms them from ``value_and_jacobian``; a
        field may override this with a cheaper closed form of the same two quantities
        (it never needs the full gradient).
        """
        _, gradient, partial_t = self.value_and_jacobian(position_n, t)
        return partial_t + matvec3(gradient, velocity_n), half_curl(gradient)

    def prepared(self) -> "AbstractWindField":
        """The same field in a form for repeated evaluation (``simulate`` calls this once).

        Fields whose evaluation repeats work that depends on their parameters only
        (``FrozenTurbulence``: each mode's wave vector and velocity amplitude) return an
        equivalent field with that work done once; the result is a function of this
        field's leaves, so gradients and ``vmap`` pass through it. Default: ``self``.
        """
        return self

    def __add__(self, other: "AbstractWindField") -> "Sum":
        if not isinstance(other, AbstractWindField):
            return NotImplemented
        left = self.fields if isinstance(self, Sum) else (self,)
        right = other.fields if isinstance(other, Sum) else (other,)
        return Sum(left + right)


class Sum(AbstractWindField):
    """Superposition of several wind fields (what ``a + b`` returns)."""

    fields: tuple[AbstractWindField, ...]

    def __call__(self, position_n: Vec3, t: Scalar) -> Vec3:
        total = self.fields[0](position_n, t)
        for field in self.fields[1:]:
            total = total + field(position_n, t)
        return total

    def prepared(self) -> "Sum":
        return Sum(tuple(field.prepared() for field in self.fields))

    def value_and_jacobian(self, position_n: Vec3, t: Scalar) -> tuple[Vec3, Mat3, Vec3]:
        wind, gradient, partial_t = self.fields[0].value_and_jacobian(position_n, t)
        for field in self.fields[1:]:
            w, g, p = field.value_and_jacobian(position_n, t)
            wind, gradient, partial_t = wind + w, gradient + g, partial_t + p
        return wind, gradient, partial_t

    def rate_and_rotation(self, position_n: Vec3, t: Scalar, velocity_n: Vec3) -> tuple[Vec3, Vec3]:
        rate, rotation = self.fields[0].rate_and_rotation(position_n, t, velocity_n)
        for field in self.fields[1:]:
            r, w = field.rate_and_rotation(position_n, t, velocity_n)
            rate, rotation = rate + r, rotation + w
        return rate, rotation


class Calm(AbstractWindField):
    """No wind anywhere (what ``wind=None`` means)."""

    def __call__(self, position_n: Vec3, t: Scalar) -> Vec3:
        return jnp.zeros_like(jnp.asarray(position_n))


class Constant(AbstractWindField):
    """Steady, uniform wind.

    **Arguments:**

    - ``velocity_n``: the velocity of the air relative to the Earth (where
      the air goes), NED components in the navigation frame, m/s, shape (3,).
      A wind *from* the west is ``(0, +U, 0)``. (``velocity_ned`` is its old,
      deprecated name.)
    """

    velocity_n: Array

    def __init__(self, velocity_n: VecLike | None = None, *, velocity_ned: VecLike | None = None):
        if velocity_ned is not None:
            deprecated(
                "wind.Constant(velocity_ned=...) is now wind.Constant(velocity_n=...) (frame "
                "suffix _n: navigation frame); the old name goes in the next release."
            )
            if velocity_n is not None:
                raise ValueError("wind.Constant: give velocity_n or velocity_ned, not both.")
            velocity_n = velocity_ned
        if velocity_n is None:
            raise ValueError("wind.Constant needs velocity_n=(north, east, down) in m/s.")
        self.velocity_n = jnp.asarray(velocity_n)

    def __check_init__(self):
        if jnp.shape(self.velocity_n)[-1:] != (3,):
            raise ValueError(
                "wind.Constant(velocity_n=...) needs 3 components (north, east, down) in m/s; "
                f"got shape {jnp.shape(self.velocity_n)}."
            )

    @property
    def velocity_ned(self) -> Array:
        """Deprecated name of ``velocity_n``."""
        deprecated("wind.Constant.velocity_ned is now .velocity_n.")
        return self.velocity_n

    def __call__(self, position_n: Vec3, t: Scalar) -> Vec3:
        return jnp.broadcast_to(self.velocity_n, jnp.shape(position_n)).astype(
            jnp.result_type(self.velocity_n, position_n)
        )


class Function(AbstractWindField):
    """Turn any ``fn(position_n, t, params) -> (3,)`` into a wind field.

    ``fn`` must be a JAX-traceable, differentiable function; ``params`` is any
    pytree of arrays (the leaves can be batched, differentiated and stacked).
    ``fn`` itself is static: use the same function object for fields that
    are stacked together. An integer result is converted to floats (the position's
    dtype).

    Example: a solid-body rotation about the down axis at ``omega`` rad/s::

        def vortex(r, t, omega):
            return omega * jnp.array([-r[1], r[0], 0.0])
        field = jaxaero.wind.Function(vortex, 0.1)
    """

    fn: Callable[[Vec3, Scalar, Any], Vec3] = eqx.field(static=True)
    params: Any

    def __init__(self, fn: Callable[[Vec3, Scalar, Any], Vec3], params: Any = None):
        if not callable(fn):
            raise ValueError(
                "wind.Function(fn, params) needs a callable fn(position_n, t, params) -> (3,); "
                f"got {type(fn).__name__}."
            )
        self.fn = fn
        self.params = jax.tree.map(jnp.asarray, params)

    def __call__(self, position_n: Vec3, t: Scalar) -> Vec3:
        out = jnp.asarray(self.fn(position_n, t, self.params))
        if not jnp.issubdtype(out.dtype, jnp.inexact):
            # Integers (``jnp.array([1, 0, 0])``) have no derivative (float0): as floats.
            out = out.astype(jnp.result_type(jnp.asarray(position_n).dtype, float))
        if out.shape != (3,):
            raise ValueError(
                "wind.Function: fn(position_n, t, params) must return shape (3,) (north, east, "
                f"down wind in m/s) for a single point; it returned shape {out.shape}."
            )
        return out


def stack(fields: "list[AbstractWindField] | tuple[AbstractWindField, ...]") -> AbstractWindField:
    """Stack fields of the same structure into one batched field (leading axis = batch).

    The result is meant to be mapped over with ``jax.vmap`` /
    ``eqx.filter_vmap``, e.g. ``jax.vmap(lambda w: simulate(..., wind=w))(stack(fields))``.
    """
    fields = list(fields)
    if not fields:
        raise ValueError("wind.stack needs at least one field.")
    structures = {jax.tree.structure(f) for f in fields}
    if len(structures) != 1:
        raise ValueError(
            "wind.stack: all fields must have the same type and static configuration "
            "(e.g. the same number of turbulence modes, the same Function fn); they differ."
        )
    return jax.tree.map(lambda *xs: jnp.stack([jnp.asarray(x) for x in xs]), *fields)
