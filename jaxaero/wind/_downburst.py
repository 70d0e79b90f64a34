r"""The Oseguera–Bowles analytic downburst (NASA TM-100632, 1988).

An axisymmetric stagnation flow against the ground, exactly divergence-free:

$$u_r = \frac{\lambda R^2}{2r}\left[1 - e^{-(r/R)^2}\right]
        \left(e^{-h/z^*} - e^{-h/\varepsilon}\right),\qquad
  w = -\lambda\left[\varepsilon\left(e^{-h/\varepsilon} - 1\right)
        - z^*\left(e^{-h/z^*} - 1\right)\right] e^{-(r/R)^2},$$

$u_r$ radial outflow, $w$ vertical velocity positive *up* (the NED down
component is $-w$), $h$ altitude, $r$ the horizontal distance from the axis.
"""

import math

import jax.numpy as jnp
import numpy as np

from .._checks import concrete, require_positive, require_shape
from .._custom_types import Array, Scalar, Vec3
from ._base import AbstractWindField


def _radial_peak() -> tuple[float, float]:
    r"""$x^* = r^*/R$ maximising $(1 - e^{-x^2})/x$, and that maximum.

    Stationarity gives $2x^2 e^{-x^2} = 1 - e^{-x^2}$; Newton on
    $g(x) = (1 + 2x^2)e^{-x^2} - 1$.
    """
    x = 1.1
    for _ in range(50):
        e = math.exp(-x * x)
        g = (1.0 + 2.0 * x * x) * e - 1.0
        dg = (4.0 * x - 2.0 * x * (1.0 + 2.0 * x * x)) * e
        x -= g / dg
    return x, (1.0 - math.exp(-x * x)) / x


#: r/R of the strongest outflow (≈ 1.1209) and the value there of (1 − e^{−x²})/x (≈ 0.6382).
RADIAL_PEAK_X, RADIAL_PEAK_VALUE = _radial_peak()

# Taylor series of phi(q) = (1 - e^{-q})/q = sum_n (-q)^n/(n+1)!, used for q < _Q_SERIES.
# Truncation error < q^7/8! ~ 2.5e-19 (and 1.7e-16 on the derivative) at q = 1e-2.
_Q_SERIES = 1e-2
_PHI_COEFFS = tuple((-1.0) ** n / math.factorial(n + 1) for n in range(7))


def _phi(q):
    r"""$\varphi(q) = (1 - e^{-q})/q$, smooth at $q = 0$ ($\varphi(0) = 1$), for $q \ge 0$.

    A series below ``_Q_SERIES`` and ``-expm1(-q)/q`` above it; the unused
    branch gets a safe argument so that values *and* derivatives are finite.
    """
    small = q < _Q_SERIES
    q_big = jnp.where(small, 1.0, q)
    q_small = jnp.where(small, q, 0.0)
    series = _PHI_COEFFS[-1]
    for c in reversed(_PHI_COEFFS[:-1]):
        series = series * q_small + c
    return jnp.where(small, series, -jnp.expm1(-q_big) / q_big)


def _peak_profile(z_star, epsilon):
    r"""$\max_h (e^{-h/z^*} - e^{-h/\varepsilon}) = a^{a/(1-a)}(1 - a)$, $a = \varepsilon/z^*$."""
    a = epsilon / z_star
    return a ** (a / (1.0 - a)) * (1.0 - a)


class Downburst(AbstractWindField):
    r"""Oseguera–Bowles downburst (microburst): a divergence-free axisymmetric outflow.

    With $\Delta = (r_{N,x} - c_n,\; r_{N,y} - c_e)$, $s = |\Delta|^2 = r^2$,
    $h = -r_{N,z}$ and $Z(h) = e^{-h/z^*} - e^{-h/\varepsilon}$:

    $$\begin{aligned}
    (u_n, u_e) &= \tfrac{\lambda}{2}\,\varphi(s/R^2)\,Z(h)\,\Delta,
        \qquad \varphi(q) = \frac{1 - e^{-q}}{q},\\
    u_d &= -w = \lambda\,B(h)\,e^{-s/R^2},\qquad
        B(h) = \varepsilon\left(e^{-h/\varepsilon} - 1\right) - z^*\left(e^{-h/z^*} - 1\right),
    \end{aligned}$$

    which is the published $u_r = \frac{\lambda R^2}{2r}[1 - e^{-(r/R)^2}]Z(h)$,
    $w = -\lambda B(h) e^{-(r/R)^2}$ written without $1/r$: $\varphi$ is
    evaluated by its Taylor series near the axis, so the field, its
    ``jacfwd`` gradient (and no square root of $r^2$ anywhere) are finite and
    exact at and near $r = 0$. Continuity holds exactly:
    $\frac1r\partial_r(r u_r) = \lambda e^{-s/R^2} Z = -\partial_h w$, since
    $B' = Z$.

    Shape: the downdraft on the axis tends to $w = -\lambda(z^* - \varepsilon)$
    well above the ground; the outflow is strongest at $r^* = 1.1209\,R$ and
    $h^* = z^*\varepsilon\ln(z^*/\varepsilon)/(z^* - \varepsilon)$ (67 m for the
    defaults), where

    $$u_{\max} = \tfrac12\lambda R\,\varphi^*\,Z^*,\qquad
      \varphi^* = \max_x \frac{1 - e^{-x^2}}{x} = 0.63817,\qquad
      Z^* = a^{a/(1-a)}(1 - a),\ a = \varepsilon/z^*.$$

    Below the ground ($h < 0$, no physical meaning) the field is continued by
    point reflection, $Z(h) = -Z(-h)$ and $B(h) = B(-h)$ (horizontal outflow odd
    in $h$, vertical velocity even): this keeps it C¹ across $h = 0$ (where
    $Z = B = B' = 0$), bounded and still exactly divergence-free.

    **Arguments:**

    - ``center_ne``: $(c_n, c_e)$, horizontal position of the axis in the
      navigation frame, m, shape (2,).
    - ``max_outflow``: $u_{\max}$ > 0, m/s, the strongest horizontal outflow
      (a more intuitive handle than $\lambda$; typical severe microbursts:
      10–25 m/s). Give this *or* ``lambda_scale``.
    - ``lambda_scale``: $\lambda$ > 0, 1/s, the model's scale factor.
      ($u_{\max} = 0.1941\,\lambda R$ for the default $z^*, \varepsilon$.)
    - ``radius``: $R$ > 0, m, radius of the downdraft column (default 1000 m).
    - ``z_star``: $z^*$ > ``epsilon``, m, characteristic height out of the
      boundary layer (default 200 m).
    - ``epsilon``: $\varepsilon$ > 0, m, characteristic depth of the boundary
      layer (default 30 m).

    The defaults R = 1000 m, z* = 200 m, ε = 30 m are the values commonly used
    with this model in flight-simulation studies; the strength is left to the
    user. The parameters are array leaves: a field built with ``max_outflow``
    stores $\lambda = 2u_{\max}/(R\varphi^*Z^*)$, differentiable in all inputs.
    """

    center_ne: Array
    lambda_scale: Array
    radius: Array
    z_star: Array
    epsilon: Array

    def __init__(
        self,
        center_ne=(0.0, 0.0),
        max_outflow=None,
        *,
        lambda_scale=None,
        radius=1000.0,
        z_star=200.0,
        epsilon=30.0,
    ):
        if (max_outflow is None) == (lambda_scale is None):
            raise ValueError(
                "Downburst needs exactly one of max_outflow (m/s, the strongest horizontal "
                "outflow) or lambda_scale (1/s, the Oseguera-Bowles scale factor)."
            )
        self.center_ne = jnp.asarray(center_ne)
        self.radius = jnp.asarray(radius)
        self.z_star = jnp.asarray(z_star)
        self.epsilon = jnp.asarray(epsilon)
        require_shape(self.center_ne, (2,), "Downburst(center_ne=...) (north, east in m)")
        for name in ("radius", "z_star", "epsilon"):
            require_shape(getattr(self, name), (), f"Downburst({name}=...)")
            require_positive(getattr(self, name), f"Downburst({name}=...) (m)")
        z_star_c, epsilon_c = concrete(self.z_star), concrete(self.epsilon)
        if z_star_c is not None and epsilon_c is not None and not np.all(epsilon_c < z_star_c):
            raise ValueError(
                "Downburst(epsilon=...) must be smaller than z_star (the boundary layer lies "
                f"inside the outflow); got epsilon={epsilon_c}, z_star={z_star_c}."
            )
        if lambda_scale is None:
            max_outflow = jnp.asarray(max_outflow)
            require_shape(max_outflow, (), "Downburst(max_outflow=...)")
            require_positive(max_outflow, "Downburst(max_outflow=...) (m/s)")
            peak = RADIAL_PEAK_VALUE * _peak_profile(self.z_star, self.epsilon)
            lambda_scale = 2.0 * max_outflow / (self.radius * peak)
        self.lambda_scale = jnp.asarray(lambda_scale)
        require_shape(self.lambda_scale, (), "Downburst(lambda_scale=...)")
        require_positive(self.lambda_scale, "Downburst(lambda_scale=...) (1/s)")

    @property
    def max_outflow(self):
        r"""$u_{\max} = \tfrac12\lambda R\varphi^*Z^*$, m/s: the strongest horizontal outflow."""
        peak = RADIAL_PEAK_VALUE * _peak_profile(self.z_star, self.epsilon)
        return 0.5 * self.lambda_scale * self.radius * peak

    @property
    def max_outflow_radius(self):
        r"""$r^* = 1.1209\,R$, m: distance from the axis of the strongest outflow."""
        return RADIAL_PEAK_X * self.radius

    @property
    def max_outflow_altitude(self):
        r"""$h^* = z^*\varepsilon\ln(z^*/\varepsilon)/(z^* - \varepsilon)$, m."""
        return (
            self.z_star
            * self.epsilon
            * jnp.log(self.z_star / self.epsilon)
            / (self.z_star - self.epsilon)
        )

    def __call__(self, position_n: Vec3, t: Scalar) -> Vec3:
        delta_ne = position_n[:2] - self.center_ne
        r2 = jnp.sum(delta_ne * delta_ne)
        altitude = -position_n[2]
        # |h| with the derivative sign(h) (and +1 at h = 0, where both sides agree).
        above = altitude >= 0
        h = jnp.where(above, altitude, -altitude)
        profile = jnp.exp(-h / self.z_star) - jnp.exp(-h / self.epsilon)  # Z(|h|)
        profile = jnp.where(above, profile, -profile)  # odd continuation
        vertical = self.epsilon * jnp.expm1(-h / self.epsilon) - self.z_star * jnp.expm1(
            -h / self.z_star
        )  # B(|h|), even continuation
        q = r2 / self.radius**2
        horizontal = 0.5 * self.lambda_scale * _phi(q) * profile * delta_ne
        down = self.lambda_scale * vertical * jnp.exp(-q)
        return jnp.concatenate([horizontal, down[None]])
