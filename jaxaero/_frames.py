"""Frames, quaternions and direction-cosine matrices (DESIGN.md §2).

Conventions, fixed once:

- quaternions are scalar-first ``q = (q0, q1, q2, q3)`` with the Hamilton
  product;
- ``q_a_b`` is the attitude of frame ``b`` relative to frame ``a``; its DCM
  ``dcm_a_b = dcm_from_quat(q_a_b)`` maps ``b``-components to ``a``-components,
  ``v_a = dcm_a_b @ v_b`` (P 45);
- elementary rotations ``quat_x/y/z(angle)`` rotate the frame by ``angle``
  about its own axis, so that ``q_o_abar = quat_z(chi) ⊗ quat_y(gamma) ⊗ quat_x(mu)``.

All functions act on single vectors; batch them with ``jax.vmap``.
"""

import math

import jax
import jax.numpy as jnp

from ._custom_types import Array, Mat3, Quat, Scalar, Vec3

# Cephes (S. L. Moshier) sin/cos: pi/2 in three parts for Cody-Waite range reduction (the
# first part has few enough bits that q * part is exact), and the minimax polynomials of
# sin and cos on [-pi/4, pi/4]. Double precision: DP1-DP3 and sincof/coscof of sin.c;
# single precision: those of sinf.c.
_SINCOS_F64 = (
    (1.570796251296997070312, 7.549789415861596353e-8, 5.390302858158119053e-15),
    (1.58962301576546568060e-10, -2.50507477628578072866e-8, 2.75573136213857245213e-6,
     -1.98412698295895385996e-4, 8.33333333332211858878e-3, -1.66666666666666307295e-1),
    (-1.13585365213876817300e-11, 2.08757008419747316778e-9, -2.75573141792967388112e-7,
     2.48015872888517045348e-5, -1.38888888888730564116e-3, 4.16666666666665929218e-2),
)  # fmt: skip
_SINCOS_F32 = (
    (1.5703125, 4.837512969970703125e-4, 7.54978995489188216e-8),
    (-1.9515295891e-4, 8.3321608736e-3, -1.6666654611e-1),
    (2.443315711809948e-5, -1.388731625493765e-3, 4.166664568298827e-2),
)
#: Up to this |x| (rad) ``sincos`` was checked to be within 1 ulp (of 1) of NumPy
#: (float64; float32: checked to 1e6, where an ulp of x is already 0.06 rad).
SINCOS_EXACT_RANGE = 1e12


def _horner(z: Array, coefficients) -> Array:
    p = jnp.asarray(coefficients[0], z.dtype)
    for c in coefficients[1:]:
        p = p * z + c
    return p


@jax.custom_jvp
def sincos(x: Array) -> tuple[Array, Array]:
    """``(sin x, cos x)`` elementwise, from one range reduction, with elementwise arithmetic.

    XLA's CPU backend evaluates ``jnp.sin``/``jnp.cos`` by a scalar libm call per element
    (about 16 ns in float64, 9 ns in float32, against 1 ns for ``jnp.exp``); this is a
    branch-free Cody–Waite reduction to ``[−π/4, π/4]`` and the Cephes minimax polynomials,
    which XLA vectorises: both values for about 2 ns an element. For ``|x| <=
    SINCOS_EXACT_RANGE`` (1e12 rad; float32: 1e6) the absolute error against NumPy's
    ``sin``/``cos`` is at most machine epsilon (float64: half of it, and ≤ 1 ulp of the
    result away from its zeros; tests/test_fast_paths.py). Other float
    dtypes use ``jnp.sin``/``jnp.cos``. Derivatives (any order, forward and reverse) are
    exact: ``d sin = cos dx``, ``d cos = −sin dx``.
    """
    x = jnp.asarray(x)
    if x.dtype == jnp.float64:
        split, sin_c, cos_c = _SINCOS_F64
    elif x.dtype == jnp.float32:
        split, sin_c, cos_c = _SINCOS_F32
    else:
        return jnp.sin(x), jnp.cos(x)
    q = jnp.round(x * (2.0 / math.pi))
    r = ((x - q * split[0]) - q * split[1]) - q * split[2]
    z = r * r
    s = r + r * z * _horner(z, sin_c)
    c = 1.0 - 0.5 * z + z * z * _horner(z, cos_c)
    quadrant = q.astype(jnp.int64 if x.dtype == jnp.float64 else jnp.int32) & 3
    sin = jnp.where(quadrant == 0, s, jnp.where(quadrant == 1, c, jnp.where(quadrant == 2, -s, -c)))
    cos = jnp.where(quadrant == 0, c, jnp.where(quadrant == 1, -s, jnp.where(quadrant == 2, -c, s)))
    return sin, cos


@sincos.defjvp
def _sincos_jvp(primals, tangents):
    (x,), (dx,) = primals, tangents
    s, c = sincos(x)
    return (s, c), (c * dx, -s * dx)


def quat_mul(p: Quat, q: Quat) -> Quat:
    """Hamilton product ``p ⊗ q`` of two scalar-first quaternions."""
    p0, p1, p2, p3 = p
    q0, q1, q2, q3 = q
    return jnp.stack(
        [
            p0 * q0 - p1 * q1 - p2 * q2 - p3 * q3,
            p0 * q1 + p1 * q0 + p2 * q3 - p3 * q2,
            p0 * q2 - p1 * q3 + p2 * q0 + p3 * q1,
            p0 * q3 + p1 * q2 - p2 * q1 + p3 * q0,
        ]
    )


def quat_x(angle: Scalar) -> Quat:
    """Elementary rotation about x: ``(cos a/2, sin a/2, 0, 0)``."""
    h = 0.5 * jnp.asarray(angle)
    z = jnp.zeros_like(h)
    return jnp.stack([jnp.cos(h), jnp.sin(h), z, z])


def quat_y(angle: Scalar) -> Quat:
    """Elementary rotation about y: ``(cos a/2, 0, sin a/2, 0)``."""
    h = 0.5 * jnp.asarray(angle)
    z = jnp.zeros_like(h)
    return jnp.stack([jnp.cos(h), z, jnp.sin(h), z])


def quat_z(angle: Scalar) -> Quat:
    """Elementary rotation about z: ``(cos a/2, 0, 0, sin a/2)``."""
    h = 0.5 * jnp.asarray(angle)
    z = jnp.zeros_like(h)
    return jnp.stack([jnp.cos(h), z, z, jnp.sin(h)])


# Products of 3-vectors and 3x3 matrices, written out component by component. Under
# ``jax.vmap`` over thousands of flights, ``m @ v``, ``jnp.dot`` and ``jnp.cross`` on these
# sizes become batched matrix products (library calls on CPU, with layout copies around
# them); written out they are a few multiply-adds that XLA fuses with their neighbours.


def dot3(a: Vec3, b: Vec3) -> Scalar:
    """``a · b`` of two 3-vectors."""
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def matvec3(m: Mat3, v: Vec3) -> Vec3:
    """``m @ v`` for a 3x3 matrix and a 3-vector."""
    return m[:, 0] * v[0] + m[:, 1] * v[1] + m[:, 2] * v[2]


def rmatvec3(m: Mat3, v: Vec3) -> Vec3:
    """``m.T @ v`` for a 3x3 matrix and a 3-vector."""
    return m[0] * v[0] + m[1] * v[1] + m[2] * v[2]


def cross3(a: Vec3, b: Vec3) -> Vec3:
    """``a × b`` of two 3-vectors."""
    return jnp.stack(
        [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
    )


def matmul3(a: Mat3, b: Mat3) -> Mat3:
    """``a @ b`` for two 3x3 matrices."""
    return a[:, 0:1] * b[0:1, :] + a[:, 1:2] * b[1:2, :] + a[:, 2:3] * b[2:3, :]


def matmul3_nt(a: Mat3, b: Mat3) -> Mat3:
    """``a @ b.T`` for two 3x3 matrices."""
    return a[:, 0:1] * b[:, 0][None] + a[:, 1:2] * b[:, 1][None] + a[:, 2:3] * b[:, 2][None]


def norm3(v: Vec3) -> Scalar:
    """Euclidean length of a 3-vector."""
    return jnp.sqrt(dot3(v, v))


def dcm_from_quat(q: Quat) -> Mat3:
    """Direction-cosine matrix ``M_ab`` of ``q_ab`` (P 45); ``v_a = M_ab v_b``.

    The quaternion need not be exactly unit: the formula is the homogeneous
    one, exact for ``|q| = 1``.
    """
    q0, q1, q2, q3 = q
    return jnp.stack(
        [
            jnp.stack(
                [
                    q0 * q0 + q1 * q1 - q2 * q2 - q3 * q3,
                    2.0 * (q1 * q2 - q0 * q3),
                    2.0 * (q1 * q3 + q0 * q2),
                ]
            ),
            jnp.stack(
                [
                    2.0 * (q1 * q2 + q0 * q3),
                    q0 * q0 - q1 * q1 + q2 * q2 - q3 * q3,
                    2.0 * (q2 * q3 - q0 * q1),
                ]
            ),
            jnp.stack(
                [
                    2.0 * (q1 * q3 - q0 * q2),
                    2.0 * (q2 * q3 + q0 * q1),
                    q0 * q0 - q1 * q1 - q2 * q2 + q3 * q3,
                ]
            ),
        ]
    )


def dcm_from_quat_normalized(q: Quat) -> Mat3:
    """``M_ab`` of ``q/|q|``: the homogeneous formula divided by ``|q|²`` (exactly orthogonal).

    The models use this, so that a quaternion off unit norm by the integration
    error does not scale the velocity it rotates.
    """
    return dcm_from_quat(q) / (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])


def quat_from_dcm(m: Mat3) -> Quat:
    """Unit quaternion ``q_ab`` of a DCM ``M_ab`` (Shepperd's method, ``q0 ≥ 0``)."""
    tr = m[0, 0] + m[1, 1] + m[2, 2]
    candidates = jnp.stack(
        [
            jnp.stack([1.0 + tr, m[2, 1] - m[1, 2], m[0, 2] - m[2, 0], m[1, 0] - m[0, 1]]),
            jnp.stack(
                [m[2, 1] - m[1, 2], 1.0 + 2 * m[0, 0] - tr, m[0, 1] + m[1, 0], m[0, 2] + m[2, 0]]
            ),
            jnp.stack(
                [m[0, 2] - m[2, 0], m[0, 1] + m[1, 0], 1.0 + 2 * m[1, 1] - tr, m[1, 2] + m[2, 1]]
            ),
            jnp.stack(
                [m[1, 0] - m[0, 1], m[0, 2] + m[2, 0], m[1, 2] + m[2, 1], 1.0 + 2 * m[2, 2] - tr]
            ),
        ]
    )
    diag = jnp.stack([tr, m[0, 0], m[1, 1], m[2, 2]])
    q = candidates[jnp.argmax(diag)]
    q = q / jnp.linalg.norm(q)
    return jnp.where(q[0] < 0, -q, q)


def quat_derivative(q: Quat, omega: Vec3, gain: Scalar = 0.0) -> Quat:
    """Attitude kinematics ``dq/dt = ½ Ξ(q) ω + k ε q`` with ``ε = 1 − |q|²`` (P 31, 32).

    ``omega`` is the rotation rate of the moving frame relative to the
    reference frame, in moving-frame components, so this equals
    ``½ q ⊗ (0, ω)`` plus the norm-keeping term.
    """
    q0, q1, q2, q3 = q
    wx, wy, wz = omega
    xi_omega = jnp.stack(
        [
            -q1 * wx - q2 * wy - q3 * wz,
            q0 * wx - q3 * wy + q2 * wz,
            q3 * wx + q0 * wy - q1 * wz,
            -q2 * wx + q1 * wy + q0 * wz,
        ]
    )
    eps = 1.0 - (q0 * q0 + q1 * q1 + q2 * q2 + q3 * q3)
    return 0.5 * xi_omega + gain * eps * q


def quat_from_aero_angles(course: Scalar, inclination: Scalar, bank: Scalar) -> Quat:
    """``q_OĀ = q_z(χ_A) ⊗ q_y(γ_A) ⊗ q_x(μ_A)`` from aerodynamic angles (rad)."""
    return quat_mul(quat_mul(quat_z(course), quat_y(inclination)), quat_x(bank))


def euler_from_quat(q: Quat) -> Vec3:
    """Yaw, pitch, roll (z-y-x, rad) of ``q`` (e.g. course, inclination, bank of q_OĀ).

    Output only: the dynamics never recover angles from a quaternion. At
    pitch ±90° yaw and roll are not unique; this returns a valid pair.
    """
    m = dcm_from_quat(q / jnp.linalg.norm(q))
    yaw = jnp.arctan2(m[1, 0], m[0, 0])
    pitch = jnp.arcsin(jnp.clip(-m[2, 0], -1.0, 1.0))
    roll = jnp.arctan2(m[2, 1], m[2, 2])
    return jnp.stack([yaw, pitch, roll])


def quat_from_euler(yaw: Scalar, pitch: Scalar, roll: Scalar) -> Quat:
    """Quaternion of z-y-x Euler angles (same construction as the aerodynamic angles)."""
    return quat_from_aero_angles(yaw, pitch, roll)


def dcm_b_abar(alpha: Scalar, beta: Scalar) -> Mat3:
    """``M_BĀ(α, β)``: Ā-components to body components; ``q_ĀB = q_z(−β) ⊗ q_y(α)``."""
    sa, ca = sincos(alpha)
    sb, cb = sincos(beta)
    z = jnp.zeros_like(ca)
    return jnp.stack(
        [
            jnp.stack([ca * cb, -ca * sb, -sa]),
            jnp.stack([sb, cb, z]),
            jnp.stack([sa * cb, -sa * sb, ca]),
        ]
    )


def velocity_angles(v_o: Vec3) -> tuple[Scalar, Scalar, Scalar]:
    """Speed, course and inclination of a velocity in local NED components."""
    speed = jnp.linalg.norm(v_o)
    course = jnp.arctan2(v_o[1], v_o[0])
    inclination = jnp.arctan2(-v_o[2], jnp.hypot(v_o[0], v_o[1]))
    return speed, course, inclination


def skew(v: Vec3) -> Mat3:
    """Cross-product matrix: ``skew(a) @ b == a × b``."""
    z = jnp.zeros_like(v[0])
    return jnp.stack(
        [
            jnp.stack([z, -v[2], v[1]]),
            jnp.stack([v[2], z, -v[0]]),
            jnp.stack([-v[1], v[0], z]),
        ]
    )
