r"""The wind families of the built-in scenario as ``Sampled`` constructors.

``SteadyWind``, ``Shear``, ``Gust``, ``Downburst`` and ``Turbulence`` each
return a ``Sampled`` whose ``build`` is a small ``equinox`` module (so equal
families compare equal) turning one sample of the named parameters into a
field of ``jaxaero.wind``. They are conveniences: any field can be sampled
with ``Sampled`` directly.
"""

import math

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from .._custom_types import Array, Scalar
from .._deprecation import deprecated
from ..wind import (
    AbstractWindField,
    Constant,
    FrozenTurbulence,
    LinearShear,
    TravellingGust,
    mil_spec_turbulence,
)
from ..wind import Downburst as DownburstField
from ..wind._turbulence import SPECTRA
from ._distributions import (
    Fixed,
    as_distribution,
    describe,
    invalid,
    require_positive_support,
    scalars,
    scaled,
    support_or_none,
)
from ._sampled import Polar, Sampled

# --------------------------------------------------------------------------- steady


class SteadyBuild(eqx.Module):
    r"""$v_N = -V\cos\psi,\ v_E = -V\sin\psi,\ v_D = w$: ``Constant`` wind from ``direction``."""

    def __call__(self, speed: Scalar, direction: Scalar, down: Scalar) -> AbstractWindField:
        speed, down = jnp.asarray(speed), jnp.asarray(down)
        return Constant(jnp.stack([-speed * jnp.cos(direction), -speed * jnp.sin(direction), down]))


_DEGREES = object()


def SteadyWind(speed, direction=_DEGREES, vertical=0.0, *, direction_rad=None) -> Sampled:
    r"""A uniform wind given by speed and the meteorological direction it blows *from*.

    $$v_N = -V\cos\psi,\quad v_E = -V\sin\psi,\quad v_D = w,$$

    $\psi$ in radians clockwise from north: a wind from 0 (north) blows south,
    a wind from $3\pi/2$ (west) has a positive east component.

    **Arguments** (distributions, or numbers for ``Fixed``):

    - ``speed``: $V$, horizontal wind speed, m/s (parameter ``speed``;
      ``wind_speed`` in a ``WindDistribution``).
    - ``direction_rad``: $\psi$, where the wind comes from, **radians**
      clockwise from north (``direction`` / ``wind_direction``). Sensitivities
      to it are per radian.
    - ``vertical``: $w$, the NED *down* component, m/s (``down`` /
      ``wind_down``; default 0).
    - ``direction``: deprecated: the same direction in **degrees** (as before
      issue 13); converted to radians with a ``DeprecationWarning``.

    Speed and direction are a ``Polar`` pair (components ``north``, ``east``;
    ``wind_north``, ``wind_east`` in a ``WindDistribution``): the direction is
    circular, so sweeps rank the sensitivity to the wind's north and east
    components, not to the direction.

    The TOML form (``[wind.steady]``) keeps ``direction`` in degrees.
    """
    if direction is not _DEGREES:
        if direction_rad is not None:
            raise ValueError(
                "SteadyWind: give direction_rad (radians), not also the deprecated direction "
                "(degrees)."
            )
        deprecated(
            "SteadyWind(speed, direction) in degrees is deprecated: pass "
            "SteadyWind(speed, direction_rad=...) in radians (the direction the wind comes "
            "from, clockwise from north). Converted to radians."
        )
        direction_rad = scaled(as_distribution(direction, "SteadyWind", "direction"), math.pi / 180)
    if direction_rad is None:
        raise ValueError(
            "SteadyWind(speed, direction_rad=...) needs the direction the wind comes from, "
            "radians clockwise from north."
        )
    return Sampled(
        SteadyBuild(),
        units={"speed": "m s-1", "direction": "rad", "down": "m s-1"},
        long_names={
            "speed": "steady wind speed (horizontal)",
            "direction": "direction the steady wind blows from, clockwise from north",
            "down": "steady wind, down component",
        },
        polar=Polar("speed", "direction", blows_from=True, long_name="steady wind velocity"),
        speed=as_distribution(speed, "SteadyWind", "speed"),
        direction=as_distribution(direction_rad, "SteadyWind", "direction_rad"),
        down=as_distribution(vertical, "SteadyWind", "vertical"),
    )


# --------------------------------------------------------------------------- shear


class ShearBuild(eqx.Module):
    """``LinearShear`` with north/east gradients (1/s), zero at ``reference_altitude`` (m)."""

    reference_altitude: Array

    def __init__(self, reference_altitude):
        (self.reference_altitude,), _ = scalars("Shear", reference_altitude=reference_altitude)

    def __call__(self, north: Scalar, east: Scalar) -> AbstractWindField:
        north, east = jnp.asarray(north), jnp.asarray(east)
        gradient = jnp.stack([north, east, jnp.zeros_like(north)])
        return LinearShear(jnp.zeros_like(gradient), gradient, self.reference_altitude)


def Shear(gradient_north=0.0, gradient_east=0.0, reference_altitude=1000.0) -> Sampled:
    r"""Linear altitude shear, zero at ``reference_altitude`` (``jaxaero.wind.LinearShear``).

    $$\Delta V_{W,N}(h) = (G_N, G_E, 0)\,(h - h_{\mathrm{ref}}),\qquad h = -r_{N,z},$$

    added to the steady wind, which is therefore the wind at $h_{\mathrm{ref}}$.

    **Arguments:**

    - ``gradient_north``, ``gradient_east``: $G_N$, $G_E$, change of the north /
      east wind per metre of climb, 1/s (parameters ``north``, ``east``;
      ``shear_north``, ``shear_east`` in a ``WindDistribution``; default 0).
    - ``reference_altitude``: $h_{\mathrm{ref}}$, m (default 1000; not sampled).
    """
    return Sampled(
        ShearBuild(reference_altitude),
        units={"north": "s-1", "east": "s-1"},
        long_names={
            "north": "north wind change per metre of climb",
            "east": "east wind change per metre of climb",
        },
        north=as_distribution(gradient_north, "Shear", "gradient_north"),
        east=as_distribution(gradient_east, "Shear", "gradient_east"),
    )


# --------------------------------------------------------------------------- gust

NAMED_DIRECTIONS = {
    "north": (1.0, 0.0, 0.0),
    "south": (-1.0, 0.0, 0.0),
    "east": (0.0, 1.0, 0.0),
    "west": (0.0, -1.0, 0.0),
    "down": (0.0, 0.0, 1.0),
    "up": (0.0, 0.0, -1.0),
}


def _direction(value, owner: str, name: str) -> tuple[float, float, float]:
    if isinstance(value, str):
        if value not in NAMED_DIRECTIONS:
            raise ValueError(
                f"{owner}({name}={value!r}) is invalid: {name} must be a 3-vector (north, east, "
                f"down) or one of {', '.join(NAMED_DIRECTIONS)}."
            )
        return NAMED_DIRECTIONS[value]
    try:
        v = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        v = np.full(0, np.nan)
    if v.shape != (3,) or not np.all(np.isfinite(v)) or not np.linalg.norm(v) > 0:
        raise ValueError(
            f"{owner}({name}={value!r}) is invalid: {name} must be a finite, non-zero "
            "3-vector (north, east, down)."
        )
    return tuple(float(x) for x in v)


class GustBuild(eqx.Module):
    """A ``TravellingGust`` met at time ``start`` by a flyer at ``encounter_speed`` (``Gust``)."""

    speed: Array
    encounter_speed: Array
    direction: tuple[float, float, float] = eqx.field(static=True)
    component: tuple[float, float, float] = eqx.field(static=True)

    def __init__(self, direction="north", component="up", speed=0.0, encounter_speed=90.0):
        self.direction = _direction(direction, "Gust", "direction")
        self.component = _direction(component, "Gust", "component")
        (self.speed, self.encounter_speed), c = scalars(
            "Gust", speed=speed, encounter_speed=encounter_speed
        )
        if c["speed"] is not None and c["encounter_speed"] is not None:
            if not c["encounter_speed"] > c["speed"]:
                raise invalid(
                    "Gust",
                    {"speed": self.speed, "encounter_speed": self.encounter_speed},
                    "encounter_speed must be > speed (the flyer must catch up with the gust)",
                )

    def __call__(self, amplitude: Scalar, length: Scalar, start: Scalar) -> AbstractWindField:
        amplitude = jnp.asarray(amplitude)
        component = np.asarray(self.component) / np.linalg.norm(self.component)
        component = jnp.asarray(component, dtype=amplitude.dtype)
        return TravellingGust(
            amplitude=amplitude * component,
            direction=jnp.asarray(self.direction, dtype=amplitude.dtype),
            length=length,
            speed=self.speed,
            start=(self.encounter_speed - self.speed) * start,
        )


def Gust(
    amplitude, length, start, *, direction="north", component="up", speed=0.0, encounter_speed=90.0
) -> Sampled:
    r"""A travelling 1−cos gust (``jaxaero.wind.TravellingGust``) met at a sampled time.

    The gust is a slab normal to ``direction`` with velocity
    $A\,\hat c\,\tfrac12(1 - \cos 2\pi s/\ell)$ inside it. Its position is
    sampled as an *encounter time* $t_s$: a flyer leaving the origin at $t = 0$
    and moving along ``direction`` at ``encounter_speed`` $V$ reaches the
    gust's leading edge at $t_s$, i.e. the field's leading edge starts at
    $s_0 = (V - c)\,t_s$ along ``direction`` (the gust itself moving at $c$ =
    ``speed``) and the flyer is inside the gust for about $\ell/(V - c)$.
    E.g. 90 m/s north and $t_s$ = 10 s: the gust begins 900 m north of the
    origin.

    **Arguments** (parameters ``amplitude``, ``length``, ``start``; prefixed
    ``gust_`` in a ``WindDistribution``):

    - ``amplitude``: $A$, peak gust speed along ``component``, m/s.
    - ``length``: $\ell$ > 0, the whole 1−cos length, m.
    - ``start``: $t_s$, s.
    - ``direction``: the direction the gust profile varies (and travels) along,
      NED 3-vector or ``"north"``, ``"east"``, … (static; default north).
    - ``component``: the direction of the gust velocity, NED 3-vector or
      ``"up"``, ``"down"``, ``"north"``, … (static; default ``"up"``: a positive
      amplitude is an updraft).
    - ``speed``: $c$, m/s, the gust's own speed along ``direction`` (default 0:
      a frozen gust).
    - ``encounter_speed``: $V$ > ``speed``, m/s (default 90).
    """
    length = as_distribution(length, "Gust", "length")
    require_positive_support(length, "Gust", "length")
    return Sampled(
        GustBuild(direction, component, speed, encounter_speed),
        units={"amplitude": "m s-1", "length": "m", "start": "s"},
        long_names={
            "amplitude": "gust amplitude",
            "length": "gust length (whole 1-cos)",
            "start": "gust encounter time",
        },
        amplitude=as_distribution(amplitude, "Gust", "amplitude"),
        length=length,
        start=as_distribution(start, "Gust", "start"),
    )


# --------------------------------------------------------------------------- downburst

DOWNBURST_NAMES = ("north", "east", "max_outflow", "radius", "z_star", "epsilon")
DOWNBURST_UNITS = dict.fromkeys(DOWNBURST_NAMES, "m") | {"max_outflow": "m s-1"}
DOWNBURST_LONG_NAMES = {
    "north": "downburst axis, north position",
    "east": "downburst axis, east position",
    "max_outflow": "downburst maximum outflow",
    "radius": "downburst downdraft radius",
    "z_star": "downburst outflow height scale",
    "epsilon": "downburst boundary layer depth",
}


class DownburstBuild(eqx.Module):
    """An Oseguera–Bowles ``jaxaero.wind.Downburst`` from scalar parameters."""

    def __call__(self, north, east, max_outflow, radius, z_star, epsilon) -> AbstractWindField:
        return DownburstField(
            center_ne=jnp.stack([jnp.asarray(north), jnp.asarray(east)]),
            max_outflow=max_outflow,
            radius=radius,
            z_star=z_star,
            epsilon=epsilon,
        )


def Downburst(north, east, max_outflow, radius=1000.0, z_star=200.0, epsilon=30.0) -> Sampled:
    """An Oseguera–Bowles downburst (``jaxaero.wind.Downburst``) with sampled position and size.

    **Arguments** (distributions, or numbers for ``Fixed``; parameter names as
    the arguments, ``downburst_<argument>`` in a ``WindDistribution``):

    - ``north``, ``east``: position of the downdraft axis in the navigation
      frame, m.
    - ``max_outflow``: > 0, the strongest horizontal outflow, m/s.
    - ``radius``: > 0, radius of the downdraft column, m (default 1000).
    - ``z_star``: > 0, characteristic height out of the boundary layer, m
      (default 200; ~ the altitude scale of the outflow).
    - ``epsilon``: > 0 and below ``z_star`` for every sample, the boundary
      layer depth, m (default 30).
    """
    values = (north, east, max_outflow, radius, z_star, epsilon)
    d = {
        n: as_distribution(v, "Downburst", n) for n, v in zip(DOWNBURST_NAMES, values, strict=True)
    }
    for name in DOWNBURST_NAMES[2:]:
        require_positive_support(d[name], "Downburst", name)
    eps, z = support_or_none(d["epsilon"]), support_or_none(d["z_star"])
    if eps is not None and z is not None and not eps[1] < z[0]:
        raise ValueError(
            f"Downburst(epsilon={describe(d['epsilon'])}, z_star={describe(d['z_star'])}) is "
            "invalid: every sample of epsilon must be below every sample of z_star (the "
            f"boundary layer lies inside the outflow); epsilon reaches {eps[1]}, z_star goes "
            f"down to {z[0]}."
        )
    return Sampled(DownburstBuild(), units=DOWNBURST_UNITS, long_names=DOWNBURST_LONG_NAMES, **d)


# --------------------------------------------------------------------------- turbulence


class TurbulenceBuild(eqx.Module):
    """One ``FrozenTurbulence`` realisation per key, advected with ``advection_n`` (m/s)."""

    form: str = eqx.field(static=True)
    num_modes: int = eqx.field(static=True)
    kappa_range: tuple[float, float] = eqx.field(static=True)

    def __init__(self, form="von_karman", num_modes=32, kappa_range=(0.05, 20.0)):
        if form not in SPECTRA:
            raise ValueError(
                f"Turbulence(form={form!r}) is invalid: form must be one of {', '.join(SPECTRA)}."
            )
        if isinstance(num_modes, bool) or not isinstance(num_modes, (int, np.integer)):
            raise ValueError(
                f"Turbulence(num_modes={num_modes!r}) is invalid: num_modes must be an integer."
            )
        if num_modes < 1:
            raise ValueError(
                f"Turbulence(num_modes={num_modes}) is invalid: num_modes must be >= 1."
            )
        try:
            kappa_min, kappa_max = (float(k) for k in kappa_range)
        except (TypeError, ValueError):
            kappa_min = kappa_max = math.nan
        if not 0.0 < kappa_min < kappa_max < math.inf:
            raise ValueError(
                f"Turbulence(kappa_range={kappa_range!r}) is invalid: kappa_range must be "
                "(kappa_min, kappa_max) with 0 < kappa_min < kappa_max (nondimensional k*L)."
            )
        self.form = form
        self.num_modes = int(num_modes)
        self.kappa_range = (kappa_min, kappa_max)

    def __call__(
        self, sigma: Scalar, length_scale: Scalar, *, key, advection_n=(0.0, 0.0, 0.0)
    ) -> AbstractWindField:
        return FrozenTurbulence(
            key,
            sigma,
            length_scale,
            advection_n=advection_n,
            spectrum=self.form,
            num_modes=self.num_modes,
            kappa_range=self.kappa_range,
        )


def Turbulence(
    sigma,
    length_scale,
    *,
    form: str = "von_karman",
    num_modes: int = 32,
    kappa_range: tuple[float, float] = (0.05, 20.0),
) -> Sampled:
    r"""Frozen von Kármán or Dryden turbulence (``jaxaero.wind.FrozenTurbulence``).

    Each sample gets its own realisation (random Fourier modes) from its
    realisation key; inside a ``WindDistribution`` the pattern is advected with
    the sampled steady wind (Taylor's frozen-turbulence hypothesis).

    **Arguments:**

    - ``sigma``: > 0, rms turbulence velocity per component, m/s (parameter
      ``sigma``; ``turbulence_sigma`` in a ``WindDistribution``).
    - ``length_scale``: > 0, the longitudinal integral scale $L_u$, m
      (``length_scale`` / ``turbulence_length_scale``).
    - ``form``: ``"von_karman"`` (default) or ``"dryden"`` (static).
    - ``num_modes``: number of Fourier modes (static, default 32).
    - ``kappa_range``: the nondimensional wavenumber band $kL$ (static, default
      ``(0.05, 20.0)``: about 95 % of the variance for von Kármán, and a field
      smooth enough for an ODE solver's step; ``FrozenTurbulence``'s own default
      ``(1e-2, 1e3)`` is much stiffer).

    ``Turbulence.mil_spec(intensity, altitude)`` gives the MIL-F-8785C /
    MIL-HDBK-1797 σ and L as ``Fixed`` parameters.
    """
    sigma = as_distribution(sigma, "Turbulence", "sigma")
    length_scale = as_distribution(length_scale, "Turbulence", "length_scale")
    require_positive_support(sigma, "Turbulence", "sigma")
    require_positive_support(length_scale, "Turbulence", "length_scale")
    build = TurbulenceBuild(form, num_modes, kappa_range)
    return Sampled(
        build,
        units={"sigma": "m s-1", "length_scale": "m"},
        long_names={
            "sigma": "turbulence rms velocity per component",
            "length_scale": "turbulence integral length scale",
        },
        sigma=sigma,
        length_scale=length_scale,
    )


def _mil_spec(intensity: str, altitude: float, **kwargs) -> Sampled:
    """MIL-F-8785C / MIL-HDBK-1797 medium/high-altitude turbulence as fixed parameters.

    **Arguments:**

    - ``intensity``: ``"light"``, ``"moderate"`` or ``"severe"``
      (exceedance probability 1e-2, 1e-3, 1e-5).
    - ``altitude``: m, >= 609.6 (2000 ft); see ``jaxaero.wind.mil_spec_turbulence``.
    - other keyword arguments (``form``, ``num_modes``, ``kappa_range``) go
      to ``Turbulence``.

    **Returns:** a ``Turbulence`` with ``Fixed`` σ(altitude) and L = 533.4 m.
    """
    sigma, length_scale = mil_spec_turbulence(intensity, altitude)
    return Turbulence(Fixed(sigma), Fixed(length_scale), **kwargs)


Turbulence.mil_spec = _mil_spec

#: Builds of the families above -> their names (the TOML table and parameter prefix).
FAMILIES: dict[type, str] = {
    SteadyBuild: "steady",
    ShearBuild: "shear",
    GustBuild: "gust",
    DownburstBuild: "downburst",
    TurbulenceBuild: "turbulence",
}
