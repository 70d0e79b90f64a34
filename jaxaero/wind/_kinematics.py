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

from typing import NamedTuple

import jax
import jax.numpy as jnp

from .._custom_types import Array, Mat3, Scalar, Vec3
from .._frames import cross3, matvec3, rmatvec3
from ._base import AbstractWindField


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


def half_curl(gradient: Mat3) -> Vec3:
    """``½ curl V`` from the gradient matrix ``G[i, j] = ∂V_i/∂x_j``."""
    return 0.5 * jnp.stack(
        [
            gradient[2, 1] - gradient[1, 2],
            gradient[0, 2] - gradient[2, 0],
            gradient[1, 0] - gradient[0, 1],
        ]
    )


def path_kinematics(
    field: AbstractWindField,
    position_n: Vec3,
    t: Scalar,
    velocity_o: Vec3,
    dcm_o_n: Mat3,
    transport_rate_o: Vec3,
    *,
    gradient: bool,
    air_relative: bool = False,
) -> WindKinematics:
    """Wind kinematics given the frame quantities of the earth (used by the models).

    With ``air_relative=True``, ``velocity_o`` is the air-relative velocity
    ``V_A`` and the path's kinematic velocity is ``V_K = V_A + V_W`` (P 1).
    """
    t = jnp.asarray(t, position_n.dtype)
    if gradient:
        wind_n, gradient_n, partial_t_n = field.value_and_jacobian(position_n, t)
    else:
        wind_n = field(position_n, t)
    if air_relative:
        velocity_o = velocity_o + matvec3(dcm_o_n, wind_n)
    velocity_n = rmatvec3(dcm_o_n, velocity_o)
    if gradient:
        rate_n = partial_t_n + matvec3(gradient_n, velocity_n)
        rotation_n = half_curl(gradient_n)
        rotation_o = matvec3(dcm_o_n, rotation_n)
    else:
        # The primal of this jvp is the evaluation above; XLA merges the two.
        _, rate_n = jax.jvp(field, (position_n, t), (velocity_n, jnp.ones_like(t)))
        gradient_n = partial_t_n = rotation_n = rotation_o = None
    wind_o = matvec3(dcm_o_n, wind_n)
    derivative_o = matvec3(dcm_o_n, rate_n) - cross3(transport_rate_o, wind_o)
    return WindKinematics(
        wind_n, wind_o, velocity_o, derivative_o, gradient_n, partial_t_n, rotation_n, rotation_o
    )


def kinematics(
    field: AbstractWindField,
    position_ned: Vec3,
    t: Scalar,
    velocity_ned: Vec3,
    *,
    earth=None,
    gradient: bool = True,
) -> WindKinematics:
    """Wind, gradient, time partial, total derivative along the path and rotation at a point.

    **Arguments:**

    - ``field``: a wind field.
    - ``position_ned``: navigation-frame NED position, m, shape (3,).
    - ``t``: time, s.
    - ``velocity_ned``: kinematic (Earth-relative) velocity in local NED, m/s.
    - ``earth``: ``FlatEarth()`` (default) or ``WGS84(...)``; on a round Earth
      the local frame ``O`` at the point differs from ``N`` and the transport
      rate enters the derivative.
    - ``gradient``: form the gradient and rotation (``jacfwd``); ``False`` gives
      only the total derivative (one ``jvp``).

    **Returns:** a ``WindKinematics``.
    """
    from ..earth import FlatEarth

    earth = FlatEarth() if earth is None else earth
    position_ned = jnp.asarray(position_ned)
    velocity_ned = jnp.asarray(velocity_ned, position_ned.dtype)
    if jnp.shape(position_ned) != (3,) or jnp.shape(velocity_ned) != (3,):
        raise ValueError(
            "wind.kinematics works on one point: position_ned and velocity_ned must have shape "
            f"(3,); got {jnp.shape(position_ned)} and {jnp.shape(velocity_ned)}. Use jax.vmap "
            "for many points."
        )
    position = earth.position_from_ned(position_ned)
    return path_kinematics(
        field,
        position_ned,
        t,
        velocity_ned,
        earth.dcm_o_n(position),
        earth.transport_rate_o(position, velocity_ned),
        gradient=gradient,
    )


def aerodynamic_rates(omega_ob_b: Vec3, dcm_b_o: Mat3, rotation_o: Vec3) -> Array:
    """Aerodynamic body rates ``(p, q, r)_A = ω^OB_B − M_BO ω_W`` (P 24), rad/s."""
    return omega_ob_b - matvec3(dcm_b_o, rotation_o)
