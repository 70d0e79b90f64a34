"""The Stevens & Lewis F-16 model in JAX: table lookups, aerodynamics, engine, atmosphere.

Pure functions of single samples (batch them with ``jax.vmap``), differentiable,
in the book's units (ft, slug, lbf, s; degrees for every table argument). The
data and their provenance are in ``_f16_data``. The pipeline mirrors the book's
subroutine ``F``::

    tgear, pdot, thrust               # engine: throttle gearing, power lag, thrust
    f16_aero(alpha, beta, ...)        # body-axis coefficients CX ... Cn

(The book's flat-Earth 13-state equations of motion, the check case's oracle, live in
``tests/f16_book.py``: the library flies the F-16 with its own 6-DoF models.)

**Lookups.** Every table sits on a uniform grid, so a lookup is index arithmetic
(``floor``, clip, gather), cheap under ``jit``/``vmap``. With ``smooth=False``
(the default, and what the book's check case uses) the lookup is the book's: linear
between breakpoints and linear extrapolation from the end segments — the book's
``K = INT(S)``, ``L = K + INT(SIGN(1.1, DA))`` logic computes exactly this. It is
piecewise linear: differentiable everywhere except on breakpoints (where ``jax.grad``
returns the slope of the segment to the right). With ``smooth=True`` the same
tables are interpolated by a C¹ cubic (Catmull-Rom on the uniform grid, with
linearly extrapolated ghost points, and C¹ linear extrapolation outside the
table): it passes through every table value but differs from the book between
breakpoints. Use it for gradient-based trim or fitting; use the default to
reproduce the book.

**Tables as data.** All lookups read an :class:`F16Tables` pytree (default: the
book's tables), so the coefficients can be replaced, batched or differentiated
(e.g. fitted to flight data) without touching the code.
"""

from typing import NamedTuple

import jax.numpy as jnp
import numpy as np

from .._custom_types import Array, ArrayLike, Float, Scalar
from . import _f16_data as data
from ._aero import BodyCoefficients

_DampTable = Float[ArrayLike, "9 12"]
_AlphaTable = Float[ArrayLike, "12"]
_ElevatorTable = Float[ArrayLike, "5 12"]
_BetaTable = Float[ArrayLike, "7 12"]
_ThrustTable = Float[ArrayLike, "6 6"]

__all__ = [
    "F16Tables",
    "BOOK_TABLES",
    "damp",
    "cx",
    "cy",
    "cz",
    "cm",
    "cl",
    "cn",
    "dlda",
    "dldr",
    "dnda",
    "dndr",
    "f16_aero",
    "tgear",
    "rtau",
    "pdot",
    "thrust",
]


class F16Tables(NamedTuple):
    """The tables of the model (a pytree: fields may be replaced, batched, differentiated).

    Shapes and grids are fixed (``_f16_data``): alpha -10:5:45 deg (12), elevator
    -24:12:24 deg (5), |beta| 0:5:30 deg (7), beta -30:10:30 deg (7), altitude
    0:10000:50000 ft (6), Mach 0:0.2:1 (6). Layout: ``[second argument, alpha]``
    (``thrust_*``: ``[mach, altitude]``), as in ``_f16_data``.
    """

    damp: _DampTable  #: CXq, CYr, CYp, CZq, Clr, Clp, Cmq, Cnr, Cnp vs alpha
    cx: _ElevatorTable  #: CX(alpha, el)
    cz: _AlphaTable  #: CZ(alpha) at beta = el = 0
    cm: _ElevatorTable  #: Cm(alpha, el)
    cl: _BetaTable  #: Cl(alpha, |beta|), odd in beta
    cn: _BetaTable  #: Cn(alpha, |beta|), odd in beta
    dlda: _BetaTable  #: rolling moment per unit aileron/20 deg
    dldr: _BetaTable  #: rolling moment per unit rudder/30 deg
    dnda: _BetaTable  #: yawing moment per unit aileron/20 deg
    dndr: _BetaTable  #: yawing moment per unit rudder/30 deg
    thrust_idle: _ThrustTable  #: idle thrust, lbf, [mach, altitude]
    thrust_mil: _ThrustTable  #: military thrust, lbf
    thrust_max: _ThrustTable  #: maximum (afterburner) thrust, lbf


#: The book's tables (float64 numpy; JAX converts them to its default float type).
BOOK_TABLES = F16Tables(
    damp=data.DAMP_TABLE,
    cx=data.CX_TABLE,
    cz=data.CZ_TABLE,
    cm=data.CM_TABLE,
    cl=data.CL_TABLE,
    cn=data.CN_TABLE,
    dlda=data.DLDA_TABLE,
    dldr=data.DLDR_TABLE,
    dnda=data.DNDA_TABLE,
    dndr=data.DNDR_TABLE,
    thrust_idle=data.THRUST_IDLE_TABLE,
    thrust_mil=data.THRUST_MIL_TABLE,
    thrust_max=data.THRUST_MAX_TABLE,
)


def _grid(breakpoints) -> tuple[float, float, int]:
    """(first breakpoint, spacing, number of points) of a uniform grid."""
    steps = np.diff(breakpoints)
    assert np.allclose(steps, steps[0]), "the F-16 lookups need uniform grids"
    return float(breakpoints[0]), float(steps[0]), len(breakpoints)


_ALPHA = _grid(data.ALPHA_DEG)
_ELEVATOR = _grid(data.ELEVATOR_DEG)
_BETA_ODD = _grid(np.concatenate([-data.ABS_BETA_DEG[:0:-1], data.ABS_BETA_DEG]))  # -30:5:30
_BETA = _grid(data.BETA_DEG)
_ALTITUDE = _grid(data.THRUST_ALTITUDE_FT)
_MACH = _grid(data.THRUST_MACH)


def _tables(tables: F16Tables | None) -> F16Tables:
    tables = BOOK_TABLES if tables is None else tables
    for name, expected in zip(F16Tables._fields, (np.shape(t) for t in BOOK_TABLES), strict=True):
        if np.shape(getattr(tables, name)) != expected:
            raise ValueError(
                f"F16Tables.{name} has shape {np.shape(getattr(tables, name))}; the F-16 "
                f"grids need {expected} (see jaxaero.aircraft._f16_data for the layout)."
            )
    return tables


# ---------------------------------------------------------------------------
# Uniform-grid interpolation
# ---------------------------------------------------------------------------


def _weights(x, grid: tuple[float, float, int], smooth: bool):
    """Interpolation weights for a lookup at ``x`` on a uniform ``grid`` (start, step, size).

    Linear: weights ``(1-t, t)`` on table points ``(i, i+1)``, segment ``i`` clipped to
    ``[0, size-2]`` so that ``t`` outside ``[0, 1]`` extrapolates the end segment (the
    book's rule). Smooth: Catmull-Rom weights on points ``i .. i+3`` of the table padded
    with one ghost point per side (:func:`_prepare`), at ``t`` clipped to ``[0, 1]``, plus
    the end slope times the overshoot (C¹ linear extrapolation).

    The weights are returned *dense*, one per table point (``size``, or ``size + 2``
    padded), zero away from the segment, and a lookup is a contraction of the table with
    them (:func:`_apply1`, :func:`_apply2`). That is a few more multiply-adds than
    gathering the 2 or 4 neighbours, but vectorises under ``vmap``, and its reverse
    pass is an outer product instead of a scatter-add into the table (which dominated
    the cost of gradients with respect to the tables).
    """
    start, step, size = grid
    u = (jnp.asarray(x) - start) / step
    i = jnp.clip(jnp.floor(u), 0, size - 2)
    t = u - i
    if not smooth:
        w = [1.0 - t, t]
        n = size
    else:
        tc = jnp.clip(t, 0.0, 1.0)
        over = t - tc
        t2 = tc * tc
        t3 = t2 * tc
        w = [
            0.5 * (-t3 + 2.0 * t2 - tc) + over * 0.5 * (-3.0 * t2 + 4.0 * tc - 1.0),
            0.5 * (3.0 * t3 - 5.0 * t2 + 2.0) + over * 0.5 * (9.0 * t2 - 10.0 * tc),
            0.5 * (-3.0 * t3 + 4.0 * t2 + tc) + over * 0.5 * (-9.0 * t2 + 8.0 * tc + 1.0),
            0.5 * (t3 - t2) + over * 0.5 * (3.0 * t2 - 2.0 * tc),
        ]
        n = size + 2
    # Point j gets weight w[k] where j == i + k: comparisons against a constant index
    # vector, so no gather and no scatter; the zeros elsewhere carry zero gradient.
    if jnp.ndim(i):
        raise ValueError(
            f"F-16 table lookups take one sample; got an argument of shape {jnp.shape(i)}: "
            "use jax.vmap to look up many."
        )
    offset = jnp.arange(n, dtype=t.dtype) - i
    return sum(jnp.where(offset == k, wk, 0.0) for k, wk in enumerate(w))


def _pad(table, axis: int):
    """Add one linearly extrapolated ghost point at each end of ``axis``."""
    first = 2.0 * jnp.take(table, 0, axis) - jnp.take(table, 1, axis)
    last = 2.0 * jnp.take(table, -1, axis) - jnp.take(table, -2, axis)
    return jnp.concatenate(
        [jnp.expand_dims(first, axis), table, jnp.expand_dims(last, axis)], axis=axis
    )


def _prepare(table, ndim: int, smooth: bool):
    """The table as a JAX array, ghost-padded along its last ``ndim`` axes when smooth."""
    table = jnp.asarray(table)
    if smooth:
        for axis in range(-ndim, 0):
            table = _pad(table, axis)
    return table


def _apply1(table, col):
    """Interpolate along the last axis with precomputed dense weights."""
    return table @ col


def _apply2(table, row, col):
    """Tensor-product interpolation over the last two axes of ``table`` (leading axes batch)."""
    return (table @ col) @ row


def _mirror_odd(table):
    """Extend a table given for |beta| = 0, 5, ..., 30 to beta = -30, ..., 30 as an odd function.

    ``sign(beta) * T(alpha, |beta|)`` (the book's CL/CN) equals interpolation in this
    mirrored table, including the extrapolation beyond 30 deg, and has the right
    derivative at beta = 0 (``jnp.sign`` would give zero there).
    """
    table = jnp.asarray(table)
    return jnp.concatenate([-table[..., :0:-1, :], table], axis=-2)


def _alpha(alpha_deg, smooth):
    return _weights(alpha_deg, _ALPHA, smooth)


def _elevator(elevator_deg, smooth):
    return _weights(elevator_deg, _ELEVATOR, smooth)


def _beta_odd(beta_deg, smooth):
    return _weights(beta_deg, _BETA_ODD, smooth)


def _beta(beta_deg, smooth):
    return _weights(beta_deg, _BETA, smooth)


# ---------------------------------------------------------------------------
# The book's table functions (arguments in degrees)
# ---------------------------------------------------------------------------


def damp(alpha_deg: Scalar, *, smooth: bool = False, tables: F16Tables | None = None) -> Array:
    """Damping derivatives (book subroutine ``DAMP``), per unit normalised rate.

    **Returns:** array (9,) ``[CXq, CYr, CYp, CZq, Clr, Clp, Cmq, Cnr, Cnp]`` at
    angle of attack ``alpha_deg`` (deg). They multiply ``q cbar/(2 VT)``,
    ``r b/(2 VT)``, ``p b/(2 VT)`` (rates in rad/s).
    """
    table = _prepare(_tables(tables).damp, 1, smooth)
    return _apply1(table, _alpha(alpha_deg, smooth))


def cx(
    alpha_deg: Scalar,
    elevator_deg: Scalar,
    *,
    smooth: bool = False,
    tables: F16Tables | None = None,
) -> Array:
    """Body-x force coefficient ``CX(alpha, el)`` without damping (book function ``CX``; deg)."""
    table = _prepare(_tables(tables).cx, 2, smooth)
    return _apply2(table, _elevator(elevator_deg, smooth), _alpha(alpha_deg, smooth))


def cy(beta_deg: Scalar, aileron_deg: Scalar, rudder_deg: Scalar) -> Array:
    """Side-force coefficient without damping (book function ``CY``; all arguments deg).

    ``CY = -0.02 beta + 0.021 (ail/20) + 0.086 (rdr/30)``.
    """
    return -0.02 * beta_deg + 0.021 * (aileron_deg / 20.0) + 0.086 * (rudder_deg / 30.0)


def _cz(cz0, beta_deg, elevator_deg):
    return cz0 * (1.0 - (beta_deg / 57.3) ** 2) - 0.19 * (elevator_deg / 25.0)


def cz(
    alpha_deg: Scalar,
    beta_deg: Scalar,
    elevator_deg: Scalar,
    *,
    smooth: bool = False,
    tables: F16Tables | None = None,
) -> Array:
    """Body-z force coefficient without damping (book function ``CZ``; arguments deg).

    ``CZ = CZ0(alpha) (1 - (beta/57.3)^2) - 0.19 (el/25)`` (the book's 57.3).
    """
    table = _prepare(_tables(tables).cz, 1, smooth)
    return _cz(_apply1(table, _alpha(alpha_deg, smooth)), beta_deg, elevator_deg)


def cm(
    alpha_deg: Scalar,
    elevator_deg: Scalar,
    *,
    smooth: bool = False,
    tables: F16Tables | None = None,
) -> Array:
    """Pitching-moment coefficient about ``xcgr`` without damping (book ``CM``; deg)."""
    table = _prepare(_tables(tables).cm, 2, smooth)
    return _apply2(table, _elevator(elevator_deg, smooth), _alpha(alpha_deg, smooth))


def cl(
    alpha_deg: Scalar,
    beta_deg: Scalar,
    *,
    smooth: bool = False,
    tables: F16Tables | None = None,
) -> Array:
    """Rolling-moment coefficient ``Cl(alpha, beta)`` (book function ``CL``; odd in beta; deg)."""
    table = _prepare(_mirror_odd(_tables(tables).cl), 2, smooth)
    return _apply2(table, _beta_odd(beta_deg, smooth), _alpha(alpha_deg, smooth))


def cn(
    alpha_deg: Scalar,
    beta_deg: Scalar,
    *,
    smooth: bool = False,
    tables: F16Tables | None = None,
) -> Array:
    """Yawing-moment coefficient ``Cn(alpha, beta)`` (book function ``CN``; odd in beta; deg)."""
    table = _prepare(_mirror_odd(_tables(tables).cn), 2, smooth)
    return _apply2(table, _beta_odd(beta_deg, smooth), _alpha(alpha_deg, smooth))


def _control_table(name: str, doc: str):
    def lookup(
        alpha_deg: Scalar,
        beta_deg: Scalar,
        *,
        smooth: bool = False,
        tables: F16Tables | None = None,
    ) -> Array:
        table = _prepare(getattr(_tables(tables), name), 2, smooth)
        return _apply2(table, _beta(beta_deg, smooth), _alpha(alpha_deg, smooth))

    lookup.__name__ = lookup.__qualname__ = name
    lookup.__doc__ = doc
    return lookup


dlda = _control_table(
    "dlda", "Rolling moment per unit normalised aileron (ail/20 deg), book ``DLDA(alpha, beta)``."
)
dldr = _control_table(
    "dldr", "Rolling moment per unit normalised rudder (rdr/30 deg), book ``DLDR(alpha, beta)``."
)
dnda = _control_table(
    "dnda", "Yawing moment per unit normalised aileron (ail/20 deg), book ``DNDA(alpha, beta)``."
)
dndr = _control_table(
    "dndr", "Yawing moment per unit normalised rudder (rdr/30 deg), book ``DNDR(alpha, beta)``."
)


# ---------------------------------------------------------------------------
# Aerodynamic build-up
# ---------------------------------------------------------------------------


def f16_aero(
    alpha_deg: Scalar,
    beta_deg: Scalar,
    vt_fps: Scalar,
    p: Scalar,
    q: Scalar,
    r: Scalar,
    elevator_deg: Scalar,
    aileron_deg: Scalar,
    rudder_deg: Scalar,
    xcg: Scalar = data.XCGR,
    *,
    smooth: bool = False,
    tables: F16Tables | None = None,
) -> BodyCoefficients:
    """Body-axis aerodynamic coefficients of the F-16, with the book's build-up.

    With ``dail = ail/20``, ``drdr = rdr/30``, ``b2v = b/(2 VT)``,
    ``cq = cbar q/(2 VT)`` and ``D = damp(alpha)``::

        CX = CX(alpha, el)                           + cq D_CXq
        CY = CY(beta, ail, rdr)                      + b2v (D_CYr r + D_CYp p)
        CZ = CZ(alpha, beta, el)                     + cq D_CZq
        Cl = CL + DLDA dail + DLDR drdr              + b2v (D_Clr r + D_Clp p)
        Cm = CM(alpha, el)                           + cq D_Cmq + CZ (xcgr - xcg)
        Cn = CN + DNDA dail + DNDR drdr              + b2v (D_Cnr r + D_Cnp p)
                                                     - CY (xcgr - xcg) cbar/b

    (the moment transfers use the totals CZ, CY, damping included, as the book does).

    **Arguments:**

    - ``alpha_deg``, ``beta_deg``: angle of attack and sideslip, deg.
    - ``vt_fps``: true airspeed, ft/s (only in the damping terms).
    - ``p``, ``q``, ``r``: body roll, pitch, yaw rates, rad/s.
    - ``elevator_deg``, ``aileron_deg``, ``rudder_deg``: deflections, deg (book
      signs: positive elevator trailing edge down gives negative Cm).
    - ``xcg``: centre-of-gravity position, fraction of cbar (reference 0.35).
    - ``smooth``: C¹ cubic lookups instead of the book's linear ones.
    - ``tables``: an :class:`F16Tables` (default: the book's).

    **Returns:** ``BodyCoefficients(cx, cy, cz, cl, cm, cn)``: forces ``X, Y, Z = qbar S
    (cx, cy, cz)`` along body x, y, z; moments about the actual centre of gravity
    ``L = qbar S b cl``, ``M = qbar S cbar cm``, ``N = qbar S b cn``.
    """
    t = _tables(tables)
    # One set of weights per argument; tables on the same grids are looked up together.
    w_alpha = _alpha(alpha_deg, smooth)
    c_x, c_m = _apply2(
        _prepare(jnp.stack([t.cx, t.cm]), 2, smooth), _elevator(elevator_deg, smooth), w_alpha
    )
    odd = jnp.stack([_mirror_odd(t.cl), _mirror_odd(t.cn)])
    c_l, c_n = _apply2(_prepare(odd, 2, smooth), _beta_odd(beta_deg, smooth), w_alpha)
    controls = _prepare(jnp.stack([t.dlda, t.dldr, t.dnda, t.dndr]), 2, smooth)
    d_lda, d_ldr, d_nda, d_ndr = _apply2(controls, _beta(beta_deg, smooth), w_alpha)
    c_z = _cz(_apply1(_prepare(t.cz, 1, smooth), w_alpha), beta_deg, elevator_deg)
    d = _apply1(_prepare(t.damp, 1, smooth), w_alpha)
    c_y = cy(beta_deg, aileron_deg, rudder_deg)
    dail = aileron_deg / 20.0
    drdr = rudder_deg / 30.0
    c_l = c_l + d_lda * dail + d_ldr * drdr
    c_n = c_n + d_nda * dail + d_ndr * drdr

    b2v = data.B_FT * 0.5 / vt_fps
    cq = data.CBAR_FT * q * 0.5 / vt_fps
    c_x = c_x + cq * d[0]
    c_y = c_y + b2v * (d[1] * r + d[2] * p)
    c_z = c_z + cq * d[3]
    c_l = c_l + b2v * (d[4] * r + d[5] * p)
    c_m = c_m + cq * d[6] + c_z * (data.XCGR - xcg)
    c_n = c_n + b2v * (d[7] * r + d[8] * p) - c_y * (data.XCGR - xcg) * data.CBAR_FT / data.B_FT
    return BodyCoefficients(c_x, c_y, c_z, c_l, c_m, c_n)


# ---------------------------------------------------------------------------
# Engine
# ---------------------------------------------------------------------------


def tgear(throttle: Scalar) -> Array:
    """Commanded power level, percent, from throttle in [0, 1] (book ``TGEAR``).

    ``64.94 thtl`` up to 0.77 (military power, 50 %), ``217.38 thtl - 117.38`` above.
    """
    return jnp.where(throttle <= 0.77, 64.94 * throttle, 217.38 * throttle - 117.38)


def rtau(dp: Scalar) -> Array:
    """Reciprocal time constant of the power lag, 1/s, for a power step ``dp`` (%) (book ``RTAU``).

    1.0 up to 25 %, 0.1 from 50 %, linear ``1.9 - 0.036 dp`` in between.
    """
    return jnp.where(dp <= 25.0, 1.0, jnp.where(dp >= 50.0, 0.1, 1.9 - 0.036 * dp))


def pdot(power: Scalar, commanded_power: Scalar) -> Array:
    """Rate of the engine power level, percent/s: first-order lag (book ``PDOT``).

    Above 50 % (afterburner) the lag has 1/tau = 5/s towards the command; crossing
    the 50 % boundary the target is 60 % (going up) or 40 % (going down), with
    1/tau = ``rtau(target - power)`` from below and 5/s from above.
    """
    p3, p1 = power, commanded_power
    up = p1 >= 50.0
    above = p3 >= 50.0
    target = jnp.where(up, jnp.where(above, p1, 60.0), jnp.where(above, 40.0, p1))
    inv_tau = jnp.where(above, 5.0, rtau(target - p3))
    return inv_tau * (target - p3)


def thrust(
    power: Scalar,
    altitude_ft: Scalar,
    mach: Scalar,
    *,
    smooth: bool = False,
    tables: F16Tables | None = None,
) -> Array:
    """Engine thrust, lbf, along body x (book ``THRUST``).

    Military thrust ``Tmil(h, M)`` from its table; below 50 % power linear between
    idle and military, ``Tidl + (Tmil - Tidl) power/50``; from 50 % linear between
    military and maximum, ``Tmil + (Tmax - Tmil)(power - 50)/50``. Tables are
    bilinear in altitude (ft) and Mach, extrapolated linearly beyond 0-50000 ft and
    Mach 0-1 (as the book's index arithmetic does).
    """
    t = _tables(tables)
    stacked = _prepare(jnp.stack([t.thrust_idle, t.thrust_mil, t.thrust_max]), 2, smooth)
    w_mach = _weights(mach, _MACH, smooth)
    w_alt = _weights(altitude_ft, _ALTITUDE, smooth)
    t_idle, t_mil, t_max = _apply2(stacked, w_mach, w_alt)
    return jnp.where(
        power < 50.0,
        t_idle + (t_mil - t_idle) * power * 0.02,
        t_mil + (t_max - t_mil) * (power - 50.0) * 0.02,
    )


# ---------------------------------------------------------------------------
# Atmosphere
# ---------------------------------------------------------------------------
