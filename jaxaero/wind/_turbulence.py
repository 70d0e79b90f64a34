r"""Frozen isotropic turbulence: random Fourier modes with a Dryden or von Kármán spectrum.

The field is a smooth, divergence-free function of position and time,

$$V_{W,N}(r, t) = \sigma \sum_{n=1}^{N} \alpha_n\, \hat e_n
  \cos\!\Big(\frac{\kappa_n}{L}\,\hat k_n\cdot(r - U t) + \phi_n\Big),
  \qquad \hat e_n \perp \hat k_n,$$

so its gradient, curl (gust rates) and time derivative are those of ``jax.jacfwd``
of the field, like those of every other field. They are formed in closed form from the
same ``sincos`` per mode as the wind: ``value_and_jacobian`` (gradient and time partial;
``jaxaero.wind.kinematics``) and ``rate_and_rotation`` (the rate along a path and half the
curl, without the gradient matrix; the 6-DoF models).
"""

import functools
import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .._checks import concrete, require_positive, require_shape
from .._custom_types import Array, Mat3, Scalar, Vec3
from .._deprecation import deprecated
from .._frames import cross3, dot3, matvec3, sincos
from ._base import AbstractWindField

SPECTRA = ("von_karman", "dryden")

#: von Kármán constant a = Γ(1/3)/(√π Γ(5/6)) = 1.33898… (the textbook "1.339"): with it the
#: longitudinal spectrum integrates to exactly σ².
VON_KARMAN_A = math.gamma(1.0 / 3.0) / (math.sqrt(math.pi) * math.gamma(5.0 / 6.0))
#: von Kármán energy-spectrum constant C = 55/(9π), from ∫E(k)dk = 3σ²/2.
VON_KARMAN_C = 55.0 / (9.0 * math.pi)


def energy_spectrum(kappa, spectrum: str = "von_karman"):
    r"""Nondimensional 3-D energy spectrum $\hat E(\kappa) = E(k)/(\sigma^2 L)$, $\kappa = kL$.

    $$\text{Dryden: } \hat E = \frac{8}{\pi}\frac{\kappa^4}{(1+\kappa^2)^3},\qquad
      \text{von Kármán: } \hat E = \frac{55}{9\pi}\frac{(a\kappa)^4}{(1+(a\kappa)^2)^{17/6}},
      \ a = 1.33898,$$

    both normalised so that $\int_0^\infty \hat E\,d\kappa = 3/2$ (i.e.
    $\int E\,dk = \tfrac32\sigma^2$, $\sigma^2$ per component).

    **Arguments:**

    - ``kappa``: $\kappa = kL$ (any shape).
    - ``spectrum``: ``"von_karman"`` or ``"dryden"``.
    """
    if spectrum == "dryden":
        k2 = kappa * kappa
        return (8.0 / math.pi) * k2 * k2 / (1.0 + k2) ** 3
    if spectrum == "von_karman":
        ak2 = (VON_KARMAN_A * kappa) ** 2
        return VON_KARMAN_C * ak2 * ak2 / (1.0 + ak2) ** (17.0 / 6.0)
    raise ValueError(f"spectrum must be one of {SPECTRA}; got {spectrum!r}.")


# MIL-F-8785C Figure 7 (also MIL-HDBK-1797): rms turbulence intensity, ft/s, against altitude,
# ft, for the probability-of-exceedance curves 1e-2 ("light"), 1e-3 ("moderate") and 1e-5
# ("severe"). Numbers as tabulated in JSBSim's FGWinds.cpp (POE_Table rows 3, 4 and 6).
_MIL_ALTITUDE_FT = (500.0, 1750.0, 3750.0, 7500.0, 15000.0, 25000.0, 35000.0, 45000.0,
                    55000.0, 65000.0, 75000.0, 80000.0)  # fmt: skip
_MIL_SIGMA_FT_S = {
    "light": (6.6, 6.9, 7.4, 6.7, 4.6, 2.7, 0.4, 0.0, 0.0, 0.0, 0.0, 0.0),
    "moderate": (8.6, 9.6, 10.6, 10.1, 8.0, 6.6, 5.0, 4.2, 2.7, 0.0, 0.0, 0.0),
    "severe": (15.6, 17.6, 23.0, 23.6, 22.1, 20.0, 16.0, 15.1, 12.1, 7.9, 6.2, 5.1),
}
_FT = 0.3048
_MIL_MIN_ALTITUDE = 2000.0 * _FT
#: MIL-HDBK-1797 medium/high-altitude scale length L_u = 2 L_v = 2 L_w = 1750 ft, in m.
MIL_LENGTH_SCALE = 1750.0 * _FT


def mil_spec_turbulence(intensity: str, altitude) -> tuple[Array, Array]:
    r"""MIL-F-8785C / MIL-HDBK-1797 medium/high-altitude turbulence: ``(sigma, length_scale)``.

    Above 2000 ft the specifications take the turbulence as isotropic, with
    $\sigma_u = \sigma_v = \sigma_w = \sigma(h)$ read from the
    probability-of-exceedance curves of MIL-F-8785C Figure 7 (linear
    interpolation in altitude between the tabulated points 500, 1750, 3750,
    7500, 15 000, …, 80 000 ft) and the scale length $L_u = 2L_v = 2L_w$ =
    1750 ft = 533.4 m. In this module's isotropic form ``length_scale`` is
    $L_u$ (the longitudinal integral scale; the transverse spectra then carry
    $L_v = L_u/2$ automatically). Examples: at 10 000 ft "moderate" gives
    σ = 9.4 ft/s = 2.87 m/s.

    - ``"light"``: exceedance probability 10⁻²; ``"moderate"``: 10⁻³;
      ``"severe"``: 10⁻⁵.

    MIL-HDBK-1797 uses 1750 ft for both the Dryden and von Kármán forms
    (MIL-F-8785C gives 2500 ft for its von Kármán form); pass ``length_scale``
    yourself for another choice. The low-altitude model (below 1000 ft,
    σ and L depending on the 20 ft wind and on altitude) is not provided.

    **Arguments:**

    - ``intensity``: ``"light"``, ``"moderate"`` or ``"severe"``.
    - ``altitude``: m, at least 2000 ft (609.6 m); traceable.

    **Returns:** ``(sigma, length_scale)`` in m/s and m.
    """
    if intensity not in _MIL_SIGMA_FT_S:
        raise ValueError(
            f"mil_spec_turbulence(intensity=...) must be one of {tuple(_MIL_SIGMA_FT_S)}; "
            f"got {intensity!r}."
        )
    altitude = jnp.asarray(altitude)
    value = concrete(altitude)
    if value is not None and not np.all(value >= _MIL_MIN_ALTITUDE - 1e-9):
        raise ValueError(
            "mil_spec_turbulence covers the medium/high-altitude model only (altitude >= "
            f"2000 ft = 609.6 m); got altitude={value} m."
        )
    table = jnp.asarray(_MIL_SIGMA_FT_S[intensity], dtype=jnp.result_type(altitude, float))
    alt_ft = jnp.asarray(_MIL_ALTITUDE_FT, dtype=table.dtype)
    sigma = jnp.interp(altitude / _FT, alt_ft, table) * _FT
    return sigma, jnp.full_like(sigma, MIL_LENGTH_SCALE)


@functools.partial(
    jax.jit, static_argnames=("num_modes", "kappa_min", "kappa_max", "spectrum", "dtype")
)
def _draw_modes(key, num_modes, kappa_min, kappa_max, spectrum, dtype):
    """The nondimensional random modes of one realisation (see ``FrozenTurbulence``)."""
    key_dir, key_pol, key_phase, key_kappa = jax.random.split(key, 4)
    wave = jax.random.normal(key_dir, (num_modes, 3), dtype)
    wave = wave / jnp.linalg.norm(wave, axis=-1, keepdims=True)
    pol = jax.random.normal(key_pol, (num_modes, 3), dtype)
    pol = pol - jnp.sum(pol * wave, axis=-1, keepdims=True) * wave
    pol = pol / jnp.linalg.norm(pol, axis=-1, keepdims=True)
    dlog = math.log(kappa_max / kappa_min) / num_modes
    within = jax.random.uniform(key_kappa, (num_modes,), dtype)
    kappa = jnp.exp(math.log(kappa_min) + (jnp.arange(num_modes, dtype=dtype) + within) * dlog)
    amplitude = 2.0 * jnp.sqrt(energy_spectrum(kappa, spectrum) * kappa * dlog)
    phase = jax.random.uniform(key_phase, (num_modes,), dtype, 0.0, 2.0 * math.pi)
    # Stored (3, num_modes): one row per NED component, modes contiguous (see __call__).
    return kappa, amplitude, wave.T, pol.T, phase


class FrozenTurbulence(AbstractWindField):
    r"""Frozen, homogeneous, isotropic turbulence as a sum of random Fourier modes.

    $$V_{W,N}(r, t) = \sigma \sum_{n=1}^{N} \alpha_n\,\hat e_n
      \cos\!\Big(\frac{\kappa_n}{L}\,\hat k_n\cdot(r - U t) + \phi_n\Big),
      \qquad \alpha_n = 2\sqrt{\hat E(\kappa_n)\,\kappa_n\,\Delta},$$

    where, for the realisation chosen by ``key``: $\hat k_n$ is uniform on the
    unit sphere; $\hat e_n$ is a unit vector uniform in the plane
    $\perp \hat k_n$ (so every mode, hence the field, is exactly
    divergence-free); $\phi_n$ is uniform on $[0, 2\pi)$; and the
    nondimensional wavenumbers $\kappa_n = k_n L$ are drawn one per
    logarithmic bin, uniformly in $\ln\kappa$ within bin $n$ of $N$ equal bins
    of width $\Delta = \ln(\kappa_{\max}/\kappa_{\min})/N$. $\hat E$ is
    :func:`energy_spectrum` (Dryden or von Kármán). Each mode carries the
    ensemble-mean energy $\tfrac14\sigma^2\alpha_n^2 = \sigma^2\hat E(\kappa_n)\kappa_n\Delta$,
    an unbiased estimate of the spectrum's energy in its bin, so the ensemble
    (over keys) has exactly the isotropic velocity spectrum tensor of $E(k)$
    restricted to $[\kappa_{\min}, \kappa_{\max}]/L$. Its one-sided 1-D spectra
    along any line ($\int_0^\infty\Phi\,d\Omega$ = variance) are then

    $$\text{Dryden: }\Phi_u = \sigma^2\frac{2L}{\pi}\frac{1}{1 + (L\Omega)^2},\quad
      \Phi_v = \sigma^2\frac{L}{\pi}\frac{1 + 3(L\Omega)^2}{(1 + (L\Omega)^2)^2};$$
    $$\text{von Kármán: }\Phi_u = \sigma^2\frac{2L}{\pi}\frac{1}{(1 + (aL\Omega)^2)^{5/6}},\quad
      \Phi_v = \sigma^2\frac{L}{\pi}\frac{1 + \frac83(aL\Omega)^2}{(1 + (aL\Omega)^2)^{11/6}},$$

    the textbook (MIL-F-8785C, MIL-HDBK-1797) longitudinal ($u$) and
    transverse ($v$, $w$) forms with $L = L_u = 2L_v = 2L_w$, for
    $\kappa_{\min} \ll L\Omega \ll \kappa_{\max}$.

    **Band limits.** The variance represented is $\sigma^2 f$ with
    $f = \tfrac23\int_{\kappa_{\min}}^{\kappa_{\max}}\hat E\,d\kappa$ (the
    spectrum is *not* renormalised): for the default band
    $[10^{-2}, 10^{3}]$, $f$ = 0.9983 (Dryden) and 0.9880 (von Kármán); for
    $[10^{-2}, 10^2]$, 0.9830 and 0.9445. The small eddies dominate the
    gradient: gust rates (curl) grow without bound as $\kappa_{\max}$ grows
    (their variance diverges for both spectra), and high wavenumbers make an
    ODE solver take small steps. For an airframe of span $b$, eddies much
    smaller than $b$ are not felt as a rotation: $\kappa_{\max} \approx 2\pi L/b$
    is a sensible choice.

    The modes' random quantities are stored nondimensionally (``kappa``,
    ``amplitude`` = $\alpha_n$, ``wave_direction`` = $\hat k_n$ and
    ``velocity_direction`` = $\hat e_n$ as (3, N) arrays, one column per mode,
    ``phase``); ``sigma``,
    ``length_scale`` and ``advection_n`` enter at call time, so they can be
    differentiated, swept and batched without redrawing the realisation.
    Construction is traceable: ``eqx.filter_vmap(lambda k: FrozenTurbulence(k,
    sigma=1.0, length_scale=533.4))(jax.random.split(key, 64))`` builds 64
    realisations.

    **Arguments:**

    - ``key``: a JAX PRNG key (``jax.random.key(seed)``) selecting the realisation.
    - ``sigma``: $\sigma$ > 0, m/s, rms turbulence velocity per component (of the
      full, untruncated spectrum; see band limits).
    - ``length_scale``: $L$ > 0, m, the longitudinal integral scale $L_u$.
    - ``advection_n``: $U$, m/s, navigation-frame NED, shape (3,): the velocity the frozen
      pattern moves with (normally the mean wind). It is *not* added to the
      output: add a ``Constant`` (or shear) field for the mean wind itself.
      Default zero (a stationary pattern). (``advection_ned``: its old, deprecated name.)
    - ``spectrum``: ``"von_karman"`` (default) or ``"dryden"`` (static).
    - ``num_modes``: $N$, number of Fourier modes (static, default 128).
    - ``kappa_range``: $(\kappa_{\min}, \kappa_{\max})$, the nondimensional
      wavenumber band $kL$ (static, default ``(1e-2, 1e3)``).

    See also :func:`mil_spec_turbulence` and :meth:`FrozenTurbulence.mil_spec`.
    """

    sigma: Array
    length_scale: Array
    advection_n: Array
    kappa: Array
    amplitude: Array
    wave_direction: Array
    velocity_direction: Array
    phase: Array
    spectrum: str = eqx.field(static=True)
    kappa_range: tuple[float, float] = eqx.field(static=True)

    def __init__(
        self,
        key,
        sigma,
        length_scale,
        *,
        advection_n=(0.0, 0.0, 0.0),
        spectrum: str = "von_karman",
        num_modes: int = 128,
        kappa_range: tuple[float, float] = (1e-2, 1e3),
        advection_ned=None,
    ):
        if advection_ned is not None:
            deprecated(
                "FrozenTurbulence(advection_ned=...) is now advection_n=... (frame suffix _n: "
                "navigation frame); the old name goes in the next release."
            )
            advection_n = advection_ned
        if spectrum not in SPECTRA:
            raise ValueError(
                f"FrozenTurbulence(spectrum=...) must be one of {SPECTRA}; got {spectrum!r}."
            )
        if isinstance(num_modes, bool) or not isinstance(num_modes, (int, np.integer)):
            raise ValueError(f"FrozenTurbulence(num_modes=...) must be an int; got {num_modes!r}.")
        if num_modes < 1:
            raise ValueError(f"FrozenTurbulence(num_modes=...) must be >= 1; got {num_modes}.")
        kappa_min, kappa_max = (float(k) for k in kappa_range)
        if not 0.0 < kappa_min < kappa_max:
            raise ValueError(
                "FrozenTurbulence(kappa_range=(kappa_min, kappa_max)) needs "
                f"0 < kappa_min < kappa_max (nondimensional k*L); got {kappa_range}."
            )
        if isinstance(key, (int, np.integer)):
            raise ValueError(
                "FrozenTurbulence(key=...) must be a JAX PRNG key, e.g. jax.random.key(0); "
                f"got the integer {key}."
            )
        self.sigma = jnp.asarray(sigma)
        self.length_scale = jnp.asarray(length_scale)
        self.advection_n = jnp.asarray(advection_n)
        require_shape(self.sigma, (), "FrozenTurbulence(sigma=...)")
        require_shape(self.length_scale, (), "FrozenTurbulence(length_scale=...)")
        require_shape(self.advection_n, (3,), "FrozenTurbulence(advection_n=...)")
        require_positive(self.sigma, "FrozenTurbulence(sigma=...) (m/s)")
        require_positive(self.length_scale, "FrozenTurbulence(length_scale=...) (m)")
        self.spectrum = spectrum
        self.kappa_range = (kappa_min, kappa_max)

        dtype = jnp.result_type(self.sigma, self.length_scale, float)
        modes = _draw_modes(key, num_modes, kappa_min, kappa_max, spectrum, jnp.dtype(dtype))
        self.kappa, self.amplitude, self.wave_direction, self.velocity_direction, self.phase = modes

    @classmethod
    def mil_spec(cls, key, intensity: str, altitude, **kwargs) -> "FrozenTurbulence":
        """A realisation with the MIL-F-8785C / MIL-HDBK-1797 medium/high-altitude σ and L.

        ``intensity`` is ``"light"``, ``"moderate"`` or ``"severe"``, ``altitude``
        in m (>= 609.6 m); other keyword arguments go to ``FrozenTurbulence``.
        See :func:`mil_spec_turbulence`.
        """
        sigma, length_scale = mil_spec_turbulence(intensity, altitude)
        return cls(key, sigma, length_scale, **kwargs)

    def prepared(self) -> "FourierModes":
        r"""The same field as a plain sum of modes: wave vectors $\mathbf k_n$ and velocity
        amplitudes $\mathbf a_n$ formed once (``simulate`` calls this before integrating),
        so each evaluation reads fewer numbers and does no division."""
        wavenumber = self.kappa / self.length_scale
        return FourierModes(
            wave_vector=self.wave_direction * wavenumber,
            mode_velocity=self.velocity_direction * (self.sigma * self.amplitude),
            phase=self.phase,
            advection_n=self.advection_n,
        )

    @property
    def advection_ned(self) -> Array:
        """Deprecated name of ``advection_n``."""
        deprecated("advection_ned is now advection_n.")
        return self.advection_n

    def resolved_variance_fraction(self) -> Array:
        r"""$\tfrac16\sum_n\alpha_n^2$: this realisation's share of $\tfrac32\sigma^2$."""
        return jnp.sum(self.amplitude**2, axis=-1) / 6.0

    def __call__(self, position_n: Vec3, t: Scalar) -> Vec3:
        return self.prepared()(position_n, t)

    def value_and_jacobian(self, position_n: Vec3, t: Scalar) -> tuple[Vec3, Mat3, Vec3]:
        r"""Wind, gradient and time partial in closed form (one ``sincos`` per mode).

        With $\theta_n = \mathbf k_n\cdot(r - Ut) + \phi_n$, $\mathbf k_n = (\kappa_n/L)\hat k_n$
        and $\mathbf a_n = \sigma\alpha_n\hat e_n$: $V = \sum_n \mathbf a_n\cos\theta_n$,
        $\partial V/\partial r = -\sum_n \sin\theta_n\,\mathbf a_n\mathbf k_n^{\mathsf T}$,
        $\partial V/\partial t = -(\partial V/\partial r)\,U$ — the values of
        ``jax.jacfwd`` of ``__call__`` (to rounding), about 1.5× faster on CPU. Both are
        evaluated by :class:`FourierModes` (``self.prepared()``).
        """
        return self.prepared().value_and_jacobian(position_n, t)

    def rate_and_rotation(self, position_n: Vec3, t: Scalar, velocity_n: Vec3) -> tuple[Vec3, Vec3]:
        """Rate along a path and half-curl in closed form (see ``FourierModes``)."""
        return self.prepared().rate_and_rotation(position_n, t, velocity_n)


class FourierModes(AbstractWindField):
    r"""A frozen sum of Fourier modes, $V(r, t) = \sum_n \mathbf a_n\cos(\mathbf k_n\cdot(r - Ut)
    + \phi_n)$: what ``FrozenTurbulence.prepared()`` returns (the same field, its
    per-mode products formed once).

    **Arguments** (one column per mode, as in ``FrozenTurbulence``):

    - ``wave_vector``: $\mathbf k_n$, rad/m, shape (3, N).
    - ``mode_velocity``: $\mathbf a_n$, m/s, shape (3, N).
    - ``phase``: $\phi_n$, rad, shape (N,).
    - ``advection_n``: $U$, m/s, shape (3,).
    """

    wave_vector: Array
    mode_velocity: Array
    phase: Array
    advection_n: Array

    @property
    def advection_ned(self) -> Array:
        """Deprecated name of ``advection_n``."""
        deprecated("advection_ned is now advection_n.")
        return self.advection_n

    def _phases(self, position_n: Vec3, t: Scalar):
        r"""$\sin\theta_n$, $\cos\theta_n$ for all modes. The vectors are stored (3, N), modes
        along the last axis, and contracted component by component: under ``vmap`` every
        operation then runs along the contiguous mode axis of each lane (a (3, N) @ (3,)
        contraction per lane is a batched small matrix product, about twice as slow on CPU).
        """
        moved = position_n - self.advection_n * t
        # dot3 and cross3 index the first axis, so they act column by column on (3, N).
        return sincos(dot3(self.wave_vector, moved) + self.phase)

    def __call__(self, position_n: Vec3, t: Scalar) -> Vec3:
        _, cos = self._phases(position_n, t)
        return jnp.sum(self.mode_velocity * cos, axis=-1)

    def value_and_jacobian(self, position_n: Vec3, t: Scalar) -> tuple[Vec3, Mat3, Vec3]:
        """Closed form (see ``FrozenTurbulence.value_and_jacobian``); the wind bit for bit as
        ``__call__`` forms it."""
        sin, cos = self._phases(position_n, t)
        wind = jnp.sum(self.mode_velocity * cos, axis=-1)
        gradient = -jnp.sum(
            (self.mode_velocity * sin)[:, None, :] * self.wave_vector[None, :, :], axis=-1
        )
        return wind, gradient, -matvec3(gradient, self.advection_n)

    def rate_and_rotation(self, position_n: Vec3, t: Scalar, velocity_n: Vec3) -> tuple[Vec3, Vec3]:
        r"""Closed form without the gradient matrix:
        $\partial V/\partial t + (\partial V/\partial r)\,v
        = -\sum_n \mathbf a_n \sin\theta_n\,\mathbf k_n\cdot(v - U)$ and
        $\tfrac12\nabla\times V = -\tfrac12\sum_n \sin\theta_n\,\mathbf k_n\times\mathbf a_n$.

        Six sums over the modes (three components each) instead of the gradient's nine
        (under ``vmap`` on CPU, each sum over the mode axis of every lane is what costs).
        """
        sin, _ = self._phases(position_n, t)
        k, a = self.wave_vector, self.mode_velocity
        v = velocity_n - self.advection_n
        rate = -jnp.sum(a * (sin * dot3(k, v)), axis=-1)
        return rate, -0.5 * jnp.sum(cross3(k, a) * sin, axis=-1)
