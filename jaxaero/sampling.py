r"""Distributions over wind fields, for Monte Carlo sweeps.

Two layers, both plain data (``equinox`` modules whose parameters are array
leaves):

- scalar distributions (``Fixed``, ``Normal``, ``Uniform``,
  ``TruncatedNormal``, ``LogNormal``): ``sample(key, shape)``, ``mean()``,
  ``std()``, ``to_config()``;
- wind components (``SteadyWind``, ``Shear``, ``Gust``, ``Downburst``,
  ``Turbulence``) whose fields are scalar distributions, each turning one
  sample of its named parameters into a field of ``jaxaero.wind``; and
  ``WindDistribution``, their sum.

Sample ``i`` of a ``WindDistribution`` depends on ``(key, i)`` only:
``k_i = jax.random.fold_in(key, i)`` is split into a parameter key and a
turbulence realisation key, and each parameter draws from
``jax.random.fold_in(parameter_key, crc32(name))``. So samples drawn in chunks
equal those drawn at once, and a parameter's samples do not change when
another component is added or removed.

Example::

    dist = jaxaero.sampling.WindDistribution.default()
    params = dist.sample_parameters(key, 1000)       # {"wind_speed": (1000,), ...}
    keys = dist.sample_keys(key, 1000)               # turbulence realisations
    wind = jax.vmap(dist.field)(params, keys)        # == dist.sample(key, 1000)
    # sensitivities: jax.jacfwd(lambda p: outcome(dist.field(p, keys[0])))(params_0)
"""

import abc
import math
import zlib
from collections.abc import Mapping
from typing import Any, ClassVar

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import scipy.stats

from ._checks import concrete
from ._custom_types import Array, Scalar
from .wind import (
    AbstractWindField,
    Calm,
    Constant,
    FrozenTurbulence,
    LinearShear,
    TravellingGust,
    mil_spec_turbulence,
)
from .wind import Downburst as DownburstField
from .wind._turbulence import SPECTRA

# --------------------------------------------------------------------------- helpers


def _float_array(value) -> Array:
    return jnp.asarray(value, dtype=float)


def _plain(value) -> float:
    """A concrete scalar as a Python float, printed at its own precision (0.005, not 0.00499…)."""
    arr = np.asarray(value)
    return float(str(arr[()])) if arr.dtype.kind == "f" else float(arr)


def _text(value) -> str:
    """A scalar for an error message: its value if concrete, else ``<traced>``."""
    arr = concrete(value)
    if arr is None or arr.dtype == object:
        return "<traced>"
    return repr(_plain(arr)) if arr.shape == () else repr(arr.tolist())


def _invalid(owner: str, args: dict, rule: str) -> ValueError:
    shown = ", ".join(f"{k}={_text(v)}" for k, v in args.items())
    return ValueError(f"{owner}({shown}) is invalid: {rule}.")


def _check_scalars(owner: str, args: dict, *, infinite_ok: tuple[str, ...] = ()) -> dict:
    """Trace-time checks: each argument a scalar, not NaN, finite unless in ``infinite_ok``.

    Returns the concrete NumPy values (``None`` for traced ones).
    """
    values = {}
    for name, value in args.items():
        if jnp.shape(value) != ():
            raise ValueError(
                f"{owner}({name}=...) must be a scalar; got shape {jnp.shape(value)}. "
                "Distributions describe one parameter; sample a batch with sample(key, shape)."
            )
        arr = concrete(value)
        if arr is not None:
            if np.isnan(arr):
                raise _invalid(owner, {name: value}, f"{name} must be a number, not NaN")
            if name not in infinite_ok and not np.isfinite(arr):
                raise _invalid(owner, {name: value}, f"{name} must be finite")
        values[name] = arr
    return values


# --------------------------------------------------------------------------- distributions


class AbstractDistribution(eqx.Module):
    """A distribution of one scalar parameter.

    Concrete distributions hold their parameters as scalar array leaves and are
    checked on construction (``ValueError`` naming the distribution, the
    argument, its value and the rule broken; skipped for traced values).
    """

    @abc.abstractmethod
    def sample(self, key, shape: tuple[int, ...] = ()) -> Array:
        """Independent samples of shape ``shape`` from PRNG key ``key``."""

    @abc.abstractmethod
    def mean(self) -> Scalar:
        """The distribution's mean."""

    @abc.abstractmethod
    def std(self) -> Scalar:
        """The distribution's standard deviation (0 for ``Fixed``)."""

    @abc.abstractmethod
    def support(self) -> tuple[float, float]:
        """``(low, high)``: every sample lies in this closed interval (bounds may be ±inf).

        Needs concrete parameters.
        """

    @abc.abstractmethod
    def to_config(self) -> dict:
        """Plain-Python description, e.g. ``{"normal": {"mean": 0.0, "std": 1.0}}``.

        Inverse: ``distribution_from_config``.
        """


class Fixed(AbstractDistribution):
    """A constant parameter: every sample is ``value``."""

    value: Array

    def __init__(self, value):
        self.value = _float_array(value)
        _check_scalars("Fixed", {"value": self.value})

    def sample(self, key, shape: tuple[int, ...] = ()) -> Array:
        return jnp.broadcast_to(self.value, shape)

    def mean(self) -> Scalar:
        return self.value

    def std(self) -> Scalar:
        return jnp.zeros_like(self.value)

    def support(self) -> tuple[float, float]:
        return _plain(self.value), _plain(self.value)

    def to_config(self) -> dict:
        return {"fixed": {"value": _plain(self.value)}}


class Normal(AbstractDistribution):
    """Normal (Gaussian) distribution with mean ``mean`` and standard deviation ``std`` >= 0."""

    loc: Array
    scale: Array

    def __init__(self, mean, std):
        self.loc = _float_array(mean)
        self.scale = _float_array(std)
        std_c = _check_scalars("Normal", {"mean": self.loc, "std": self.scale})["std"]
        if std_c is not None and not std_c >= 0:
            raise _invalid("Normal", {"std": self.scale}, "std must be >= 0")

    def sample(self, key, shape: tuple[int, ...] = ()) -> Array:
        z = jax.random.normal(key, shape, jnp.result_type(self.loc, self.scale))
        return self.loc + self.scale * z

    def mean(self) -> Scalar:
        return self.loc

    def std(self) -> Scalar:
        return self.scale

    def support(self) -> tuple[float, float]:
        if _plain(self.scale) == 0:
            return _plain(self.loc), _plain(self.loc)
        return -math.inf, math.inf

    def to_config(self) -> dict:
        return {"normal": {"mean": _plain(self.loc), "std": _plain(self.scale)}}


class Uniform(AbstractDistribution):
    """Uniform distribution on ``[low, high)``, ``low < high``, both finite."""

    low: Array
    high: Array

    def __init__(self, low, high):
        self.low = _float_array(low)
        self.high = _float_array(high)
        c = _check_scalars("Uniform", {"low": self.low, "high": self.high})
        if c["low"] is not None and c["high"] is not None and not c["low"] < c["high"]:
            raise _invalid("Uniform", {"low": self.low, "high": self.high}, "low must be < high")

    def sample(self, key, shape: tuple[int, ...] = ()) -> Array:
        u = jax.random.uniform(key, shape, jnp.result_type(self.low, self.high))
        return self.low + (self.high - self.low) * u

    def mean(self) -> Scalar:
        return 0.5 * (self.low + self.high)

    def std(self) -> Scalar:
        return (self.high - self.low) / math.sqrt(12.0)

    def support(self) -> tuple[float, float]:
        return _plain(self.low), _plain(self.high)

    def to_config(self) -> dict:
        return {"uniform": {"low": _plain(self.low), "high": _plain(self.high)}}


class TruncatedNormal(AbstractDistribution):
    """A normal distribution ``Normal(mean, std)`` restricted to ``[low, high]``.

    ``mean`` and ``std`` > 0 are those of the *untruncated* normal; ``low < high``
    may be infinite (one-sided truncation). ``mean()`` and ``std()`` are those of
    the truncated distribution (from ``scipy.stats.truncnorm``, so they need
    concrete parameters).
    """

    loc: Array
    scale: Array
    low: Array
    high: Array

    def __init__(self, mean, std, low, high):
        self.loc = _float_array(mean)
        self.scale = _float_array(std)
        self.low = _float_array(low)
        self.high = _float_array(high)
        args = {"mean": self.loc, "std": self.scale, "low": self.low, "high": self.high}
        c = _check_scalars("TruncatedNormal", args, infinite_ok=("low", "high"))
        if c["std"] is not None and not c["std"] > 0:
            raise _invalid("TruncatedNormal", {"std": self.scale}, "std must be > 0")
        if c["low"] is not None and c["high"] is not None and not c["low"] < c["high"]:
            raise _invalid(
                "TruncatedNormal", {"low": self.low, "high": self.high}, "low must be < high"
            )

    def _standard_bounds(self):
        return (self.low - self.loc) / self.scale, (self.high - self.loc) / self.scale

    def sample(self, key, shape: tuple[int, ...] = ()) -> Array:
        a, b = self._standard_bounds()
        dtype = jnp.result_type(self.loc, self.scale, self.low, self.high)
        z = jax.random.truncated_normal(key, a, b, shape, dtype)
        return jnp.clip(self.loc + self.scale * z, self.low, self.high)

    def _moments(self):
        a, b = (np.asarray(x, dtype=float) for x in self._standard_bounds())
        mean, var = scipy.stats.truncnorm.stats(
            a, b, loc=np.asarray(self.loc, float), scale=np.asarray(self.scale, float), moments="mv"
        )
        return float(mean), math.sqrt(float(var))

    def mean(self) -> Scalar:
        return np.float64(self._moments()[0])

    def std(self) -> Scalar:
        return np.float64(self._moments()[1])

    def support(self) -> tuple[float, float]:
        return _plain(self.low), _plain(self.high)

    def to_config(self) -> dict:
        return {
            "truncated_normal": {
                "mean": _plain(self.loc),
                "std": _plain(self.scale),
                "low": _plain(self.low),
                "high": _plain(self.high),
            }
        }


class LogNormal(AbstractDistribution):
    r"""Log-normal distribution: $x = m\,e^{\sigma z}$, $z \sim N(0, 1)$.

    ``median`` $m$ > 0; ``sigma`` $\sigma$ >= 0 is the standard deviation of
    $\ln x$. Mean $m e^{\sigma^2/2}$, standard deviation
    $m e^{\sigma^2/2}\sqrt{e^{\sigma^2} - 1}$. Samples are always > 0: a
    natural choice for lengths, radii and intensities.
    """

    median: Array
    sigma: Array

    def __init__(self, median, sigma):
        self.median = _float_array(median)
        self.sigma = _float_array(sigma)
        c = _check_scalars("LogNormal", {"median": self.median, "sigma": self.sigma})
        if c["median"] is not None and not c["median"] > 0:
            raise _invalid("LogNormal", {"median": self.median}, "median must be > 0")
        if c["sigma"] is not None and not c["sigma"] >= 0:
            raise _invalid(
                "LogNormal", {"sigma": self.sigma}, "sigma (of the logarithm) must be >= 0"
            )

    def sample(self, key, shape: tuple[int, ...] = ()) -> Array:
        z = jax.random.normal(key, shape, jnp.result_type(self.median, self.sigma))
        return self.median * jnp.exp(self.sigma * z)

    def mean(self) -> Scalar:
        return self.median * jnp.exp(0.5 * self.sigma**2)

    def std(self) -> Scalar:
        return self.mean() * jnp.sqrt(jnp.expm1(self.sigma**2))

    def support(self) -> tuple[float, float]:
        # Samples are strictly positive: report the smallest positive normal float.
        return float(np.finfo(np.float64).tiny), math.inf

    def to_config(self) -> dict:
        return {"log_normal": {"median": _plain(self.median), "sigma": _plain(self.sigma)}}


#: Config name -> (class, argument names), for ``distribution_from_config``.
DISTRIBUTIONS: dict[str, tuple[type, tuple[str, ...]]] = {
    "fixed": (Fixed, ("value",)),
    "normal": (Normal, ("mean", "std")),
    "uniform": (Uniform, ("low", "high")),
    "truncated_normal": (TruncatedNormal, ("mean", "std", "low", "high")),
    "log_normal": (LogNormal, ("median", "sigma")),
}


def _is_number(value) -> bool:
    return isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(
        value, (bool, np.bool_)
    )


def _config_number(value, where: str) -> float:
    if not _is_number(value):
        raise ValueError(f"{where}: must be a number; got {value!r}.")
    return float(value)


def distribution_from_config(value, *, where: str) -> AbstractDistribution:
    """A scalar distribution from its config form (the inverse of ``to_config``).

    **Arguments:**

    - ``value``: a number (``Fixed``), a one-key dict such as
      ``{"normal": {"mean": 0.0, "std": 1.0}}``, ``{"uniform": {"low": 0.0,
      "high": 8.0}}``, ``{"truncated_normal": {"mean", "std", "low", "high"}}``,
      ``{"log_normal": {"median", "sigma"}}``, ``{"fixed": {"value": 1.0}}``,
      or an ``AbstractDistribution`` (returned as is).
    - ``where``: the key path of ``value`` for error messages, e.g.
      ``"wind.gust.amplitude"``.

    **Returns:** the ``AbstractDistribution``. Raises ``ValueError`` naming
    ``where``, the bad key and the allowed values.
    """
    if isinstance(value, AbstractDistribution):
        return value
    if _is_number(value):
        try:
            return Fixed(float(value))
        except ValueError as e:
            raise ValueError(f"{where}: {e}") from e
    allowed = ", ".join(DISTRIBUTIONS)
    if not isinstance(value, Mapping) or len(value) != 1:
        raise ValueError(
            f"{where}: expected a number or a table with exactly one distribution key "
            f"(one of {allowed}), e.g. {{normal = {{mean = 0.0, std = 1.0}}}}; got {value!r}."
        )
    ((kind, args),) = value.items()
    if kind not in DISTRIBUTIONS:
        raise ValueError(f"{where}.{kind}: unknown distribution; allowed: {allowed}.")
    cls, names = DISTRIBUTIONS[kind]
    inner = f"{where}.{kind}"
    if not isinstance(args, Mapping):
        raise ValueError(f"{inner}: expected a table of {', '.join(names)}; got {args!r}.")
    for key in args:
        if key not in names:
            raise ValueError(f"{inner}.{key}: unknown key; allowed: {', '.join(names)}.")
    missing = [n for n in names if n not in args]
    if missing:
        raise ValueError(
            f"{inner}: missing key(s) {', '.join(missing)}; {kind} needs {', '.join(names)}."
        )
    numbers = [_config_number(args[n], f"{inner}.{n}") for n in names]
    try:
        return cls(*numbers)
    except ValueError as e:
        raise ValueError(f"{where}: {e}") from e


def _distribution_config(dist: AbstractDistribution):
    """Config form inside a component: a bare number for ``Fixed``."""
    return _plain(dist.value) if isinstance(dist, Fixed) else dist.to_config()


def _as_distribution(value, owner: str, name: str) -> AbstractDistribution:
    """A distribution argument: an ``AbstractDistribution`` or a number (``Fixed``)."""
    if isinstance(value, AbstractDistribution):
        return value
    if _is_number(value) or (hasattr(value, "shape") and jnp.shape(value) == ()):
        return Fixed(value)
    raise ValueError(
        f"{owner}({name}=...) must be a distribution (Fixed, Normal, Uniform, TruncatedNormal, "
        f"LogNormal) or a number; got {type(value).__name__}."
    )


def _describe(dist: AbstractDistribution) -> str:
    """``Normal(mean=100.0, std=10.0)``: a distribution for an error message."""
    try:
        ((_, args),) = dist.to_config().items()
    except (jax.errors.TracerArrayConversionError, jax.errors.ConcretizationTypeError):
        return f"{type(dist).__name__}(<traced>)"
    return f"{type(dist).__name__}({', '.join(f'{k}={v!r}' for k, v in args.items())})"


def _require_positive_support(dist: AbstractDistribution, owner: str, name: str) -> None:
    """Trace-time check that every sample of ``dist`` is > 0 (skipped for traced parameters)."""
    try:
        low, _ = dist.support()
    except (jax.errors.TracerArrayConversionError, jax.errors.ConcretizationTypeError):
        return
    if not low > 0:
        raise ValueError(
            f"{owner}({name}={_describe(dist)}) is invalid: {name} must be > 0 for every sample, "
            f"but this distribution reaches {low}. Use a LogNormal, or a Uniform or "
            "TruncatedNormal with low > 0."
        )


# --------------------------------------------------------------------------- config helpers


def _check_keys(cfg, where: str, allowed: tuple[str, ...], required: tuple[str, ...]) -> None:
    if not isinstance(cfg, Mapping):
        raise ValueError(f"{where}: expected a table of {', '.join(allowed)}; got {cfg!r}.")
    for key in cfg:
        if key not in allowed:
            raise ValueError(f"{where}.{key}: unknown key; allowed: {', '.join(allowed)}.")
    missing = [k for k in required if k not in cfg]
    if missing:
        raise ValueError(f"{where}: missing key(s) {', '.join(missing)}.")


def _config_vector(value, where: str) -> tuple[float, float, float]:
    if (
        not isinstance(value, (list, tuple))
        or len(value) != 3
        or not all(_is_number(v) for v in value)
    ):
        raise ValueError(
            f"{where}: must be a list of 3 numbers (north, east, down); got {value!r}."
        )
    return tuple(float(v) for v in value)


def _construct(cls, where: str, *args, **kwargs):
    """``cls(*args, **kwargs)``, with the config path prefixed to its ``ValueError``."""
    try:
        return cls(*args, **kwargs)
    except ValueError as e:
        raise ValueError(f"{where}: {e}") from e


def _nonzero_vector(value, owner: str, name: str) -> tuple[float, float, float]:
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


# --------------------------------------------------------------------------- components


class AbstractWindComponent(eqx.Module):
    """One family of a wind distribution: named scalar distributions -> one wind field.

    ``names`` are the parameter names (unique across components), in a fixed
    order; ``build(params, key)`` makes the ``jaxaero.wind`` field of one
    sample, as a pure, differentiable function of ``params[name]``.
    """

    @abc.abstractmethod
    def distributions(self) -> dict[str, AbstractDistribution]:
        """``{parameter name: distribution}``, in the order of ``names``."""

    @abc.abstractmethod
    def build(self, params: Mapping[str, Scalar], key=None) -> AbstractWindField:
        """The wind field of one sample (``key`` selects a turbulence realisation)."""

    @abc.abstractmethod
    def to_config(self) -> dict:
        """Plain-Python (TOML-serialisable) description; inverse ``from_config``."""

    @property
    def names(self) -> tuple[str, ...]:
        """The parameter names of this component."""
        return tuple(self.distributions())


class SteadyWind(AbstractWindComponent):
    r"""A uniform wind given by speed and the meteorological direction it blows *from*.

    $$v_N = -V\cos\psi,\quad v_E = -V\sin\psi,\quad v_D = w,$$

    $\psi$ in degrees clockwise from north: a wind from 0° (north) blows south,
    a wind from 270° (west) has a positive east component.

    **Arguments** (distributions, or numbers for ``Fixed``):

    - ``speed``: $V$, horizontal wind speed, m/s (parameter ``wind_speed``).
    - ``direction``: $\psi$, where the wind comes from, degrees clockwise from
      north (``wind_direction``).
    - ``vertical``: $w$, the NED *down* component, m/s (``wind_down``; default 0).
    """

    speed: AbstractDistribution
    direction: AbstractDistribution
    vertical: AbstractDistribution

    CONFIG_KEYS: ClassVar[tuple[str, ...]] = ("speed", "direction", "vertical")

    def __init__(self, speed, direction, vertical=0.0):
        self.speed = _as_distribution(speed, "SteadyWind", "speed")
        self.direction = _as_distribution(direction, "SteadyWind", "direction")
        self.vertical = _as_distribution(vertical, "SteadyWind", "vertical")

    def distributions(self) -> dict[str, AbstractDistribution]:
        return {
            "wind_speed": self.speed,
            "wind_direction": self.direction,
            "wind_down": self.vertical,
        }

    def velocity_ned(self, params: Mapping[str, Scalar]) -> Array:
        """The wind vector $(v_N, v_E, v_D)$, m/s, of one sample."""
        speed, down = jnp.asarray(params["wind_speed"]), jnp.asarray(params["wind_down"])
        psi = jnp.deg2rad(params["wind_direction"])
        return jnp.stack([-speed * jnp.cos(psi), -speed * jnp.sin(psi), down])

    def build(self, params: Mapping[str, Scalar], key=None) -> AbstractWindField:
        return Constant(self.velocity_ned(params))

    def to_config(self) -> dict:
        return {
            "speed": _distribution_config(self.speed),
            "direction": _distribution_config(self.direction),
            "vertical": _distribution_config(self.vertical),
        }

    @classmethod
    def from_config(cls, cfg: Mapping, where: str = "wind.steady") -> "SteadyWind":
        _check_keys(cfg, where, cls.CONFIG_KEYS, ("speed", "direction"))
        args = {k: distribution_from_config(v, where=f"{where}.{k}") for k, v in cfg.items()}
        return _construct(cls, where, **args)


class Shear(AbstractWindComponent):
    r"""Linear altitude shear, zero at ``reference_altitude`` (``jaxaero.wind.LinearShear``).

    $$\Delta V_{W,N}(h) = (G_N, G_E, 0)\,(h - h_{\mathrm{ref}}),\qquad h = -r_{N,z},$$

    added to the steady wind, which is therefore the wind at $h_{\mathrm{ref}}$.

    **Arguments:**

    - ``gradient_north``, ``gradient_east``: $G_N$, $G_E$, change of the north /
      east wind per metre of climb, 1/s (parameters ``shear_north``,
      ``shear_east``; each default 0).
    - ``reference_altitude``: $h_{\mathrm{ref}}$, m (default 1000).
    """

    gradient_north: AbstractDistribution
    gradient_east: AbstractDistribution
    reference_altitude: Array

    CONFIG_KEYS: ClassVar[tuple[str, ...]] = (
        "gradient_north",
        "gradient_east",
        "reference_altitude",
    )

    def __init__(self, gradient_north=0.0, gradient_east=0.0, reference_altitude=1000.0):
        self.gradient_north = _as_distribution(gradient_north, "Shear", "gradient_north")
        self.gradient_east = _as_distribution(gradient_east, "Shear", "gradient_east")
        self.reference_altitude = _float_array(reference_altitude)
        _check_scalars("Shear", {"reference_altitude": self.reference_altitude})

    def distributions(self) -> dict[str, AbstractDistribution]:
        return {"shear_north": self.gradient_north, "shear_east": self.gradient_east}

    def build(self, params: Mapping[str, Scalar], key=None) -> AbstractWindField:
        north, east = jnp.asarray(params["shear_north"]), jnp.asarray(params["shear_east"])
        gradient = jnp.stack([north, east, jnp.zeros_like(north)])
        return LinearShear(jnp.zeros_like(gradient), gradient, self.reference_altitude)

    def to_config(self) -> dict:
        return {
            "gradient_north": _distribution_config(self.gradient_north),
            "gradient_east": _distribution_config(self.gradient_east),
            "reference_altitude": _plain(self.reference_altitude),
        }

    @classmethod
    def from_config(cls, cfg: Mapping, where: str = "wind.shear") -> "Shear":
        _check_keys(cfg, where, cls.CONFIG_KEYS, ())
        args = {}
        for k, v in cfg.items():
            if k == "reference_altitude":
                args[k] = _config_number(v, f"{where}.{k}")
            else:
                args[k] = distribution_from_config(v, where=f"{where}.{k}")
        return _construct(cls, where, **args)


_NAMED_DIRECTIONS = {
    "north": (1.0, 0.0, 0.0),
    "south": (-1.0, 0.0, 0.0),
    "east": (0.0, 1.0, 0.0),
    "west": (0.0, -1.0, 0.0),
    "down": (0.0, 0.0, 1.0),
    "up": (0.0, 0.0, -1.0),
}


def _direction(value, owner: str, name: str) -> tuple[float, float, float]:
    if isinstance(value, str):
        if value not in _NAMED_DIRECTIONS:
            raise ValueError(
                f"{owner}({name}={value!r}) is invalid: {name} must be a 3-vector (north, east, "
                f"down) or one of {', '.join(_NAMED_DIRECTIONS)}."
            )
        return _NAMED_DIRECTIONS[value]
    return _nonzero_vector(value, owner, name)


def _direction_config(vector: tuple[float, float, float]):
    for name, v in _NAMED_DIRECTIONS.items():
        if v == vector:
            return name
    return list(vector)


class Gust(AbstractWindComponent):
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

    **Arguments:**

    - ``amplitude``: $A$, peak gust speed along ``component``, m/s (parameter
      ``gust_amplitude``).
    - ``length``: $\ell$ > 0, the whole 1−cos length, m (``gust_length``).
    - ``start``: $t_s$, s (``gust_start``).
    - ``direction``: the direction the gust profile varies (and travels) along,
      NED 3-vector or ``"north"``, ``"east"``, … (static; default north).
    - ``component``: the direction of the gust velocity, NED 3-vector or
      ``"up"``, ``"down"``, ``"north"``, … (static; default ``"up"``: a positive
      amplitude is an updraft).
    - ``speed``: $c$, m/s, the gust's own speed along ``direction`` (default 0:
      a frozen gust).
    - ``encounter_speed``: $V$ > ``speed``, m/s (default 90).
    """

    amplitude: AbstractDistribution
    length: AbstractDistribution
    start: AbstractDistribution
    speed: Array
    encounter_speed: Array
    direction: tuple[float, float, float] = eqx.field(static=True)
    component: tuple[float, float, float] = eqx.field(static=True)

    CONFIG_KEYS: ClassVar[tuple[str, ...]] = (
        "amplitude",
        "length",
        "start",
        "direction",
        "component",
        "speed",
        "encounter_speed",
    )

    def __init__(
        self,
        amplitude,
        length,
        start,
        *,
        direction="north",
        component="up",
        speed=0.0,
        encounter_speed=90.0,
    ):
        self.amplitude = _as_distribution(amplitude, "Gust", "amplitude")
        self.length = _as_distribution(length, "Gust", "length")
        self.start = _as_distribution(start, "Gust", "start")
        _require_positive_support(self.length, "Gust", "length")
        self.direction = _direction(direction, "Gust", "direction")
        self.component = _direction(component, "Gust", "component")
        self.speed = _float_array(speed)
        self.encounter_speed = _float_array(encounter_speed)
        c = _check_scalars("Gust", {"speed": self.speed, "encounter_speed": self.encounter_speed})
        if c["speed"] is not None and c["encounter_speed"] is not None:
            if not c["encounter_speed"] > c["speed"]:
                raise _invalid(
                    "Gust",
                    {"speed": self.speed, "encounter_speed": self.encounter_speed},
                    "encounter_speed must be > speed (the flyer must catch up with the gust)",
                )

    def distributions(self) -> dict[str, AbstractDistribution]:
        return {
            "gust_amplitude": self.amplitude,
            "gust_length": self.length,
            "gust_start": self.start,
        }

    def build(self, params: Mapping[str, Scalar], key=None) -> AbstractWindField:
        amplitude = jnp.asarray(params["gust_amplitude"])
        component = np.asarray(self.component) / np.linalg.norm(self.component)
        component = jnp.asarray(component, dtype=amplitude.dtype)
        start_m = (self.encounter_speed - self.speed) * params["gust_start"]
        return TravellingGust(
            amplitude=amplitude * component,
            direction=jnp.asarray(self.direction, dtype=amplitude.dtype),
            length=params["gust_length"],
            speed=self.speed,
            start=start_m,
        )

    def to_config(self) -> dict:
        return {
            "amplitude": _distribution_config(self.amplitude),
            "length": _distribution_config(self.length),
            "start": _distribution_config(self.start),
            "direction": _direction_config(self.direction),
            "component": _direction_config(self.component),
            "speed": _plain(self.speed),
            "encounter_speed": _plain(self.encounter_speed),
        }

    @classmethod
    def from_config(cls, cfg: Mapping, where: str = "wind.gust") -> "Gust":
        _check_keys(cfg, where, cls.CONFIG_KEYS, ("amplitude", "length", "start"))
        args = {}
        for k, v in cfg.items():
            path = f"{where}.{k}"
            if k in ("speed", "encounter_speed"):
                args[k] = _config_number(v, path)
            elif k in ("direction", "component"):
                args[k] = v if isinstance(v, str) else _config_vector(v, path)
            else:
                args[k] = distribution_from_config(v, where=path)
        return _construct(cls, where, **args)


class Downburst(AbstractWindComponent):
    """An Oseguera–Bowles downburst (``jaxaero.wind.Downburst``) with sampled position and size.

    **Arguments** (distributions, or numbers for ``Fixed``; parameter names
    ``downburst_<argument>``):

    - ``north``, ``east``: position of the downdraft axis in the navigation
      frame, m.
    - ``max_outflow``: > 0, the strongest horizontal outflow, m/s.
    - ``radius``: > 0, radius of the downdraft column, m (default 1000).
    - ``z_star``: > 0, characteristic height out of the boundary layer, m
      (default 200; ~ the altitude scale of the outflow).
    - ``epsilon``: > 0 and below ``z_star`` for every sample, the boundary
      layer depth, m (default 30).
    """

    north: AbstractDistribution
    east: AbstractDistribution
    max_outflow: AbstractDistribution
    radius: AbstractDistribution
    z_star: AbstractDistribution
    epsilon: AbstractDistribution

    CONFIG_KEYS: ClassVar[tuple[str, ...]] = (
        "north",
        "east",
        "max_outflow",
        "radius",
        "z_star",
        "epsilon",
    )

    def __init__(self, north, east, max_outflow, radius=1000.0, z_star=200.0, epsilon=30.0):
        for name, value in zip(
            self.CONFIG_KEYS, (north, east, max_outflow, radius, z_star, epsilon), strict=True
        ):
            setattr(self, name, _as_distribution(value, "Downburst", name))
        for name in ("max_outflow", "radius", "z_star", "epsilon"):
            _require_positive_support(getattr(self, name), "Downburst", name)
        try:
            eps_high, z_low = self.epsilon.support()[1], self.z_star.support()[0]
        except (jax.errors.TracerArrayConversionError, jax.errors.ConcretizationTypeError):
            return
        if not eps_high < z_low:
            raise ValueError(
                f"Downburst(epsilon={_describe(self.epsilon)}, z_star={_describe(self.z_star)}) is "
                "invalid: every "
                "sample of epsilon must be below every sample of z_star (the boundary layer lies "
                f"inside the outflow); epsilon reaches {eps_high}, z_star goes down to {z_low}."
            )

    def distributions(self) -> dict[str, AbstractDistribution]:
        return {f"downburst_{name}": getattr(self, name) for name in self.CONFIG_KEYS}

    def build(self, params: Mapping[str, Scalar], key=None) -> AbstractWindField:
        p = {name: jnp.asarray(params[f"downburst_{name}"]) for name in self.CONFIG_KEYS}
        return DownburstField(
            center_ne=jnp.stack([p["north"], p["east"]]),
            max_outflow=p["max_outflow"],
            radius=p["radius"],
            z_star=p["z_star"],
            epsilon=p["epsilon"],
        )

    def to_config(self) -> dict:
        return {name: _distribution_config(getattr(self, name)) for name in self.CONFIG_KEYS}

    @classmethod
    def from_config(cls, cfg: Mapping, where: str = "wind.downburst") -> "Downburst":
        _check_keys(cfg, where, cls.CONFIG_KEYS, ("north", "east", "max_outflow"))
        args = {k: distribution_from_config(v, where=f"{where}.{k}") for k, v in cfg.items()}
        return _construct(cls, where, **args)


class Turbulence(AbstractWindComponent):
    r"""Frozen von Kármán or Dryden turbulence (``jaxaero.wind.FrozenTurbulence``).

    Each sample gets its own realisation (random Fourier modes) from its
    realisation key; the pattern is advected with the sampled steady wind when
    the ``WindDistribution`` has one (Taylor's frozen-turbulence hypothesis).

    **Arguments:**

    - ``sigma``: > 0, rms turbulence velocity per component, m/s (parameter
      ``turbulence_sigma``).
    - ``length_scale``: > 0, the longitudinal integral scale $L_u$, m
      (``turbulence_length_scale``).
    - ``form``: ``"von_karman"`` (default) or ``"dryden"`` (static).
    - ``num_modes``: number of Fourier modes (static, default 32).
    - ``kappa_range``: the nondimensional wavenumber band $kL$ (static, default
      ``(0.05, 20.0)``: about 95 % of the variance for von Kármán, and a field
      smooth enough for an ODE solver's step; ``FrozenTurbulence``'s own default
      ``(1e-2, 1e3)`` is much stiffer).

    ``Turbulence.mil_spec(intensity, altitude)`` gives the MIL-F-8785C /
    MIL-HDBK-1797 σ and L as ``Fixed`` parameters.
    """

    sigma: AbstractDistribution
    length_scale: AbstractDistribution
    form: str = eqx.field(static=True)
    num_modes: int = eqx.field(static=True)
    kappa_range: tuple[float, float] = eqx.field(static=True)

    CONFIG_KEYS: ClassVar[tuple[str, ...]] = (
        "sigma",
        "length_scale",
        "intensity",
        "altitude",
        "form",
        "num_modes",
        "kappa_range",
    )

    def __init__(
        self,
        sigma,
        length_scale,
        *,
        form: str = "von_karman",
        num_modes: int = 32,
        kappa_range: tuple[float, float] = (0.05, 20.0),
    ):
        self.sigma = _as_distribution(sigma, "Turbulence", "sigma")
        self.length_scale = _as_distribution(length_scale, "Turbulence", "length_scale")
        _require_positive_support(self.sigma, "Turbulence", "sigma")
        _require_positive_support(self.length_scale, "Turbulence", "length_scale")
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

    @classmethod
    def mil_spec(cls, intensity: str, altitude: float, **kwargs) -> "Turbulence":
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
        return cls(Fixed(sigma), Fixed(length_scale), **kwargs)

    def distributions(self) -> dict[str, AbstractDistribution]:
        return {"turbulence_sigma": self.sigma, "turbulence_length_scale": self.length_scale}

    def build(
        self, params: Mapping[str, Scalar], key=None, *, advection_ned=(0.0, 0.0, 0.0)
    ) -> AbstractWindField:
        """One realisation; ``key`` (required) selects it, ``advection_ned`` moves it (m/s)."""
        if key is None:
            raise ValueError(
                "Turbulence.build(params, key) needs a PRNG key selecting the realisation "
                "(WindDistribution.sample_keys gives one per sample)."
            )
        return FrozenTurbulence(
            key,
            params["turbulence_sigma"],
            params["turbulence_length_scale"],
            advection_ned=advection_ned,
            spectrum=self.form,
            num_modes=self.num_modes,
            kappa_range=self.kappa_range,
        )

    def to_config(self) -> dict:
        return {
            "sigma": _distribution_config(self.sigma),
            "length_scale": _distribution_config(self.length_scale),
            "form": self.form,
            "num_modes": self.num_modes,
            "kappa_range": list(self.kappa_range),
        }

    @classmethod
    def from_config(cls, cfg: Mapping, where: str = "wind.turbulence") -> "Turbulence":
        _check_keys(cfg, where, cls.CONFIG_KEYS, ())
        options = {}
        if "form" in cfg:
            options["form"] = cfg["form"]
        if "num_modes" in cfg:
            n = cfg["num_modes"]
            if isinstance(n, bool) or not isinstance(n, int):
                raise ValueError(f"{where}.num_modes: must be an integer; got {n!r}.")
            options["num_modes"] = n
        if "kappa_range" in cfg:
            kr = cfg["kappa_range"]
            if not isinstance(kr, (list, tuple)) or len(kr) != 2 or not all(map(_is_number, kr)):
                raise ValueError(
                    f"{where}.kappa_range: must be a list of 2 numbers [kappa_min, kappa_max]; "
                    f"got {kr!r}."
                )
            options["kappa_range"] = tuple(float(k) for k in kr)
        preset = [k for k in ("intensity", "altitude") if k in cfg]
        explicit = [k for k in ("sigma", "length_scale") if k in cfg]
        if preset and explicit:
            raise ValueError(
                f"{where}: give either intensity and altitude (the MIL-spec preset) or sigma and "
                f"length_scale, not both; got {', '.join(preset + explicit)}."
            )
        if preset:
            if len(preset) != 2:
                raise ValueError(f"{where}: the MIL-spec preset needs both intensity and altitude.")
            altitude = _config_number(cfg["altitude"], f"{where}.altitude")
            return _construct(cls.mil_spec, where, cfg["intensity"], altitude, **options)
        if len(explicit) != 2:
            raise ValueError(
                f"{where}: missing key(s) "
                f"{', '.join(k for k in ('sigma', 'length_scale') if k not in cfg)} "
                "(or give intensity and altitude for the MIL-spec preset)."
            )
        sigma = distribution_from_config(cfg["sigma"], where=f"{where}.sigma")
        length = distribution_from_config(cfg["length_scale"], where=f"{where}.length_scale")
        return _construct(cls, where, sigma, length, **options)


# --------------------------------------------------------------------------- the distribution


_COMPONENTS: dict[str, type] = {
    "steady": SteadyWind,
    "shear": Shear,
    "gust": Gust,
    "downburst": Downburst,
    "turbulence": Turbulence,
}


def _name_tag(name: str) -> int:
    """A stable 31-bit integer per parameter name, for ``jax.random.fold_in``."""
    return zlib.crc32(name.encode()) & 0x7FFFFFFF


class WindDistribution(eqx.Module):
    r"""A distribution over wind fields: the sum of the components that are given.

    **Arguments** (each optional; ``None`` leaves the family out):

    - ``steady``: ``SteadyWind``; ``shear``: ``Shear``; ``gust``: ``Gust``;
      ``downburst``: ``Downburst``; ``turbulence``: ``Turbulence``.

    Sample $i$ uses $k_i$ = ``jax.random.fold_in(key, i)`` only:
    ``jax.random.split(k_i)`` gives the parameter key (each parameter then
    folds in a fixed tag of its name) and the turbulence realisation key. The
    turbulence pattern is advected with the sample's steady wind.
    """

    steady: SteadyWind | None = None
    shear: Shear | None = None
    gust: Gust | None = None
    downburst: Downburst | None = None
    turbulence: Turbulence | None = None

    def __check_init__(self):
        for attr, cls in _COMPONENTS.items():
            value = getattr(self, attr)
            if value is not None and not isinstance(value, cls):
                raise ValueError(
                    f"WindDistribution({attr}=...) must be a jaxaero.sampling.{cls.__name__} or "
                    f"None; got {type(value).__name__}."
                )

    def components(self) -> dict[str, AbstractWindComponent]:
        """The components that are given, ``{"steady": SteadyWind(...), ...}``, in a fixed order."""
        return {a: getattr(self, a) for a in _COMPONENTS if getattr(self, a) is not None}

    def distributions(self) -> dict[str, AbstractDistribution]:
        """``{parameter name: distribution}`` over all components, in the order of ``names``."""
        out = {}
        for component in self.components().values():
            out.update(component.distributions())
        return out

    @property
    def names(self) -> tuple[str, ...]:
        """All parameter names, in a fixed order (steady, shear, gust, downburst, turbulence)."""
        return tuple(self.distributions())

    def sample_parameters(self, key, n: int, start=0) -> dict[str, Array]:
        """Parameters of samples ``start, ..., start + n - 1``.

        **Arguments:**

        - ``key``: a JAX PRNG key.
        - ``n``: number of samples (a Python int: static under ``jit``).
        - ``start``: global index of the first sample (may be traced).

        **Returns:** ``{name: array of shape (n,)}``. Sample ``i`` depends on
        ``(key, i)`` only, so chunks concatenate to the unchunked draw exactly.
        (The draw is compiled, also when called outside ``jit``, so that eager
        and jitted calls give the same bits.)
        """
        return _draw_parameters(self, key, _check_n(n), jnp.asarray(start))

    def sample_keys(self, key, n: int, start=0) -> Array:
        """Turbulence realisation keys of samples ``start, ..., start + n - 1`` (leading axis n)."""
        return _draw_keys_jit(key, _check_n(n), jnp.asarray(start))[1]

    def field(self, params: Mapping[str, Scalar], key=None) -> AbstractWindField:
        """The wind field of one sample.

        **Arguments:**

        - ``params``: ``{name: scalar}`` for every name in ``names`` (extra keys
          are ignored); pure JAX, so ``jax.jacfwd`` / ``jax.vmap`` over it work.
        - ``key``: the sample's realisation key (``sample_keys``); needed only
          with turbulence.

        **Returns:** an ``AbstractWindField`` (``Calm`` if no component is given).
        """
        missing = [n for n in self.names if n not in params]
        if missing:
            raise ValueError(
                f"WindDistribution.field: params is missing {', '.join(missing)}; it needs every "
                f"name in WindDistribution.names ({', '.join(self.names)})."
            )
        fields = []
        mean_wind = jnp.zeros(3)
        if self.steady is not None:
            mean_wind = self.steady.velocity_ned(params)
            fields.append(Constant(mean_wind))
        for component in (self.shear, self.gust, self.downburst):
            if component is not None:
                fields.append(component.build(params))
        if self.turbulence is not None:
            fields.append(self.turbulence.build(params, key, advection_ned=mean_wind))
        if not fields:
            return Calm()
        total = fields[0]
        for f in fields[1:]:
            total = total + f
        return total

    def sample(self, key, n: int) -> AbstractWindField:
        """``n`` wind fields, batched (every leaf has leading axis ``n``), reproducible from key.

        Equal to ``jax.vmap(self.field)(self.sample_parameters(key, n), self.sample_keys(key, n))``.
        """
        return _draw_fields(self, key, _check_n(n))

    def means(self) -> dict[str, float]:
        """The mean of each parameter's distribution."""
        return {name: float(d.mean()) for name, d in self.distributions().items()}

    def scales(self) -> dict[str, float]:
        """The standard deviation of each parameter's distribution (0 for ``Fixed``)."""
        return {name: float(d.std()) for name, d in self.distributions().items()}

    def to_config(self) -> dict:
        """Plain Python (TOML-serialisable): ``{"steady": {...}, "gust": {...}, ...}``.

        The dict that goes under ``[wind]``; inverse ``from_config``. Fixed
        parameters are written as bare numbers; a MIL-spec turbulence preset as
        its σ and L.
        """
        return {attr: component.to_config() for attr, component in self.components().items()}

    @classmethod
    def from_config(cls, cfg: Mapping[str, Any], where: str = "wind") -> "WindDistribution":
        """The distribution described by ``cfg`` (the dict under ``[wind]``).

        Each key (``steady``, ``shear``, ``gust``, ``downburst``, ``turbulence``)
        is a table of that component's constructor arguments; distributions are
        numbers or one-key tables (see ``distribution_from_config``). Raises
        ``ValueError`` naming the key path, e.g. ``wind.gust.lenght: unknown
        key; allowed: amplitude, length, ...``.
        """
        _check_keys(cfg, where, tuple(_COMPONENTS), ())
        return cls(**{k: _COMPONENTS[k].from_config(v, f"{where}.{k}") for k, v in cfg.items()})

    @classmethod
    def default(cls) -> "WindDistribution":
        """The built-in scenario environment: a maneuver from the origin at 1000 m, north at 90 m/s.

        - steady wind: speed uniform 0–8 m/s, from a direction uniform 0–360°;
        - shear: north and east gradients normal(0, 0.005 1/s), zero at 1000 m;
        - a frozen vertical 1−cos gust (updraft for positive amplitude) varying
          along north: amplitude normal(2, 1) m/s, length uniform 50–150 m, met
          at 90 m/s after a time uniform 0.5–2.5 s (leading edge 45–225 m north, so
          that a Half-Cuban Eight, which pulls up after 2 s and comes back over the
          start, crosses it on the way out and again on the way back);
        - von Kármán turbulence, σ uniform 0.5–2 m/s (light to moderate),
          L = 300 m, 32 modes, κ in (0.05, 20).
        """
        return cls(
            steady=SteadyWind(Uniform(0.0, 8.0), Uniform(0.0, 360.0)),
            shear=Shear(Normal(0.0, 0.005), Normal(0.0, 0.005), reference_altitude=1000.0),
            gust=Gust(
                Normal(2.0, 1.0),
                Uniform(50.0, 150.0),
                Uniform(0.5, 2.5),
                direction="north",
                component="up",
                encounter_speed=90.0,
            ),
            turbulence=Turbulence(
                Uniform(0.5, 2.0),
                Fixed(300.0),
                form="von_karman",
                num_modes=32,
                kappa_range=(0.05, 20.0),
            ),
        )


def _check_n(n) -> int:
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 0:
        raise ValueError(
            f"WindDistribution: n must be a non-negative Python int (static under jit); got {n!r}."
        )
    return int(n)


def _draw_keys(key, n: int, start) -> tuple[Array, Array]:
    """Parameter and realisation keys of samples ``start .. start + n - 1``.

    ``jax.random.split(jax.random.fold_in(key, i))`` for each global index ``i``.
    """
    indices = start + jnp.arange(n, dtype=jnp.result_type(start, int))
    keys = jax.vmap(lambda i: jax.random.split(jax.random.fold_in(key, i)))(indices)
    return keys[:, 0], keys[:, 1]


_draw_keys_jit = eqx.filter_jit(_draw_keys)


@eqx.filter_jit
def _draw_parameters(dist: WindDistribution, key, n: int, start) -> dict[str, Array]:
    parameter_keys, _ = _draw_keys(key, n, start)
    dists = dist.distributions()

    def one(k):
        return {name: d.sample(jax.random.fold_in(k, _name_tag(name))) for name, d in dists.items()}

    return jax.vmap(one)(parameter_keys)


@eqx.filter_jit
def _draw_fields(dist: WindDistribution, key, n: int) -> AbstractWindField:
    start = jnp.asarray(0)
    return jax.vmap(dist.field)(_draw_parameters(dist, key, n, start), _draw_keys(key, n, start)[1])
