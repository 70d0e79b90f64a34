"""Wind kinematics along a flight path: gradient, total derivative, rotation (DESIGN.md §3).

This is the one place where wind derivatives are formed. Everything comes
from automatic differentiation of the field function itself (P 9–15, 25):

- ``G_N = ∂V_W,N/∂r_N`` and ``∂V_W,N/∂t`` by ``jax.jacfwd`` (through the field's
  ``value_and_jacobian``, which may give the same derivatives in closed form);
- the total derivative relative to the local frame ``O``, in ``O`` components,
  ``(dV_W/dt)^O_O = M_ON (∂V_W,N/∂t + G_N M_NO V_K,O) − ω^EO_O × V_W,O``
  (flat Earth: ``M_ON = I``, ``ω^EO = 0``, giving P 15);
- the air's rotation ``ω_W = ½ curl V_W``.

With ``gradient=False`` only the total derivative is formed, by a single
``jax.jvp`` along ``(ṙ_N, 1)`` — the same number, at the cost of one extra
field evaluation; the point-mass models use this in their vector field.
"""

from typing import Literal, NamedTuple

import jax
import jax.numpy as jnp

from .._custom_types import Array, Mat3, Scalar, Vec3
from .._frames import cross3, matvec3, rmatvec3
from ..earth import FlatEarth
from ._base import AbstractWindField, half_curl


class WindKinematics(NamedTuple):
    """Wind at a point on a flight path and its derivatives.

    ``wind_n``/``wind_o``: the wind, navigation-frame / local NED components (m/s);
    ``velocity_o``: the kinematic velocity ``V_K`` along which it was differentiated (local NED);
    ``derivative_o``: ``(dV_W/dt)^O`` along the path, local NED (m/s²);
    ``gradient_n``: ``∂V_W,N/∂r_N`` (1/s, 3×3; ``None`` with ``gradient=False``);
    ``partial_t_n``: ``∂V_W,N/∂t`` (m/s², ``None`` with ``gradient=False``);
    ``rotation_n``/``rotation_o``: ``½ curl V_W`` (rad/s; ``None`` with ``gradient=False``).
    """

    wind_n: Vec3
    wind_o: Vec3
    velocity_o: Vec3
    derivative_o: Vec3
    gradient_n: Mat3 | None
    partial_t_n: Vec3 | None
    rotation_n: Vec3 | None
    rotation_o: Vec3 | None


def path_kinematics(
    field: AbstractWindField,
    position_n: Vec3,
    t: Scalar,
    velocity_o: Vec3,
    dcm_o_n: Mat3,
    transport_rate_o: Vec3,
    *,
    derivatives: Literal["rate", "rotation", "gradient"],
    air_relative: bool = False,
) -> WindKinematics:
    """Wind kinematics given the frame quantities of the earth (used by the models).

    ``derivatives`` says what is formed besides the wind and its total derivative:
    ``"rate"`` nothing (one ``jax.jvp``; the point-mass models), ``"rotation"`` the air's
    rotation too (``field.rate_and_rotation``; the 6-DoF models), ``"gradient"`` also the
    gradient and time partial (``field.value_and_jacobian``). With ``air_relative=True``,
    ``velocity_o`` is the air-relative velocity ``V_A`` and the path's kinematic velocity
    is ``V_K = V_A + V_W`` (P 1).
    """
    if derivatives not in ("rate", "rotation", "gradient"):
        raise ValueError(
            f"derivatives must be 'rate', 'rotation' or 'gradient'; got {derivatives!r}."
        )
    t = jnp.asarray(t, position_n.dtype)
    gradient_n = partial_t_n = rotation_n = rotation_o = None
    if derivatives == "gradient":
        wind_n, gradient_n, partial_t_n = field.value_and_jacobian(position_n, t)
    else:
        wind_n = field(position_n, t)
    if air_relative:
        velocity_o = velocity_o + matvec3(dcm_o_n, wind_n)
    velocity_n = rmatvec3(dcm_o_n, velocity_o)
    if derivatives == "gradient":
        rate_n = partial_t_n + matvec3(gradient_n, velocity_n)
        rotation_n = half_curl(gradient_n)
    elif derivatives == "rotation":
        # Same inputs as the evaluation above: XLA merges the work they share.
        rate_n, rotation_n = field.rate_and_rotation(position_n, t, velocity_n)
    else:
        # The primal of this jvp is the evaluation above; XLA merges the two.
        _, rate_n = jax.jvp(field, (position_n, t), (velocity_n, jnp.ones_like(t)))
    if rotation_n is not None:
        rotation_o = matvec3(dcm_o_n, rotation_n)
    wind_o = matvec3(dcm_o_n, wind_n)
    derivative_o = matvec3(dcm_o_n, rate_n) - cross3(transport_rate_o, wind_o)
    return WindKinematics(
        wind_n, wind_o, velocity_o, derivative_o, gradient_n, partial_t_n, rotation_n, rotation_o
    )


def kinematics(
    field: AbstractWindField,
    position_n: Vec3,
    t: Scalar,
    velocity_o: Vec3,
    *,
    earth=None,
    gradient: bool = True,
) -> WindKinematics:
    """Wind, gradient, time partial, total derivative along the path and rotation at a point.

    **Arguments:**

    - ``field``: a wind field.
    - ``position_n``: navigation-frame NED position, m, shape (3,).
    - ``t``: time, s.
    - ``velocity_o``: kinematic (Earth-relative) velocity in local NED, m/s.
    - ``earth``: ``FlatEarth()`` (default) or ``WGS84(...)``; on a round Earth
      the local frame ``O`` at the point differs from ``N`` and the transport
      rate enters the derivative.
    - ``gradient``: form the gradient and rotation (``jacfwd``); ``False`` gives
      only the total derivative (one ``jvp``).

    **Returns:** a ``WindKinematics``.
    """
    earth = FlatEarth() if earth is None else earth
    position_n = jnp.asarray(position_n)
    velocity_o = jnp.asarray(velocity_o, position_n.dtype)
    if jnp.shape(position_n) != (3,) or jnp.shape(velocity_o) != (3,):
        raise ValueError(
            "wind.kinematics works on one point: position_n and velocity_o must have shape "
            f"(3,); got {jnp.shape(position_n)} and {jnp.shape(velocity_o)}. Use jax.vmap "
            "for many points."
        )
    position = earth.position_from_n(position_n)
    return path_kinematics(
        field,
        position_n,
        t,
        velocity_o,
        earth.dcm_o_n(position),
        earth.transport_rate_o(position, velocity_o),
        derivatives="gradient" if gradient else "rate",
    )


def aerodynamic_rates(omega_ob_b: Vec3, dcm_b_o: Mat3, rotation_o: Vec3) -> Array:
    """Aerodynamic body rates ``(p, q, r)_A = ω^OB_B − M_BO ω_W`` (P 24), rad/s."""
    return omega_ob_b - matvec3(dcm_b_o, rotation_o)
