r"""Scalar distributions: ``Fixed``, ``Normal``, ``Uniform``, ``TruncatedNormal``, ``LogNormal``.

Each holds its parameters as scalar array leaves, is checked on construction
(``ValueError`` naming the distribution, the argument, its value and the rule
broken; skipped for traced values), and has ``sample(key, shape)``,
``mean()``, ``std()``, ``support()`` and ``to_config()``.
"""

import abc
import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import scipy.stats

from .._checks import concrete
from .._custom_types import Array, Scalar

_TRACED = (jax.errors.TracerArrayConversionError, jax.errors.ConcretizationTypeError)


def plain(value) -> float:
    """A concrete scalar as a Python float, printed at its own precision (0.005, not 0.00499…)."""
    arr = np.asarray(value)
    return float(str(arr[()])) if arr.dtype.kind == "f" else float(arr)


def is_number(value) -> bool:
    """A real number that is not a boolean (TOML and Python alike)."""
    return isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(
        value, (bool, np.bool_)
    )


def _text(value) -> str:
    """A scalar for an error message: its value if concrete, else ``<traced>``."""
    arr = concrete(value)
    if arr is None or arr.dtype == object:
        return "<traced>"
    return repr(plain(arr)) if arr.shape == () else repr(arr.tolist())


def invalid(owner: str, args: dict, rule: str) -> ValueError:
    """``ValueError("Owner(a=1.0) is invalid: rule.")``."""
    shown = ", ".join(f"{k}={_text(v)}" for k, v in args.items())
    return ValueError(f"{owner}({shown}) is invalid: {rule}.")


def scalars(owner: str, infinite_ok: tuple[str, ...] = (), **args) -> tuple[list, dict]:
    """Float scalar arrays of ``args``, checked: scalar, not NaN, finite unless in ``infinite_ok``.

    **Returns:** ``(arrays in the order of args, {name: concrete NumPy value or None})``.
    """
    arrays, values = [], {}
    for name, value in args.items():
        value = jnp.asarray(value, dtype=float)
        if jnp.shape(value) != ():
            raise ValueError(
                f"{owner}({name}=...) must be a scalar; got shape {jnp.shape(value)}. "
                "Distributions describe one parameter; sample a batch with sample(key, shape)."
            )
        arr = concrete(value)
        if arr is not None:
            if np.isnan(arr):
                raise invalid(owner, {name: value}, f"{name} must be a number, not NaN")
            if name not in infinite_ok and not np.isfinite(arr):
                raise invalid(owner, {name: value}, f"{name} must be finite")
        arrays.append(value)
        values[name] = arr
    return arrays, values


def _ordered(owner: str, c: dict, low: Array, high: Array) -> None:
    if c["low"] is not None and c["high"] is not None and not c["low"] < c["high"]:
        raise invalid(owner, {"low": low, "high": high}, "low must be < high")


class AbstractDistribution(eqx.Module):
    """A distribution of one scalar parameter."""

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
        (self.value,), _ = scalars("Fixed", value=value)

    def sample(self, key, shape: tuple[int, ...] = ()) -> Array:
        return jnp.broadcast_to(self.value, shape)

    def mean(self) -> Scalar:
        return self.value

    def std(self) -> Scalar:
        return jnp.zeros_like(self.value)

    def support(self) -> tuple[float, float]:
        return plain(self.value), plain(self.value)

    def to_config(self) -> dict:
        return {"fixed": {"value": plain(self.value)}}


class Normal(AbstractDistribution):
    """Normal (Gaussian) distribution with mean ``mean`` and standard deviation ``std`` >= 0."""

    loc: Array
    scale: Array

    def __init__(self, mean, std):
        (self.loc, self.scale), c = scalars("Normal", mean=mean, std=std)
        if c["std"] is not None and not c["std"] >= 0:
            raise invalid("Normal", {"std": self.scale}, "std must be >= 0")

    def sample(self, key, shape: tuple[int, ...] = ()) -> Array:
        z = jax.random.normal(key, shape, jnp.result_type(self.loc, self.scale))
        return self.loc + self.scale * z

    def mean(self) -> Scalar:
        return self.loc

    def std(self) -> Scalar:
        return self.scale

    def support(self) -> tuple[float, float]:
        if plain(self.scale) == 0:
            return plain(self.loc), plain(self.loc)
        return -math.inf, math.inf

    def to_config(self) -> dict:
        return {"normal": {"mean": plain(self.loc), "std": plain(self.scale)}}


class Uniform(AbstractDistribution):
    """Uniform distribution on ``[low, high)``, ``low < high``, both finite."""

    low: Array
    high: Array

    def __init__(self, low, high):
        (self.low, self.high), c = scalars("Uniform", low=low, high=high)
        _ordered("Uniform", c, self.low, self.high)

    def sample(self, key, shape: tuple[int, ...] = ()) -> Array:
        u = jax.random.uniform(key, shape, jnp.result_type(self.low, self.high))
        return self.low + (self.high - self.low) * u

    def mean(self) -> Scalar:
        return 0.5 * (self.low + self.high)

    def std(self) -> Scalar:
        return (self.high - self.low) / math.sqrt(12.0)

    def support(self) -> tuple[float, float]:
        return plain(self.low), plain(self.high)

    def to_config(self) -> dict:
        return {"uniform": {"low": plain(self.low), "high": plain(self.high)}}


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
        (self.loc, self.scale, self.low, self.high), c = scalars(
            "TruncatedNormal", ("low", "high"), mean=mean, std=std, low=low, high=high
        )
        if c["std"] is not None and not c["std"] > 0:
            raise invalid("TruncatedNormal", {"std": self.scale}, "std must be > 0")
        _ordered("TruncatedNormal", c, self.low, self.high)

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
        return plain(self.low), plain(self.high)

    def to_config(self) -> dict:
        names = ("mean", "std", "low", "high")
        values = (self.loc, self.scale, self.low, self.high)
        return {"truncated_normal": {k: plain(v) for k, v in zip(names, values, strict=True)}}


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
        (self.median, self.sigma), c = scalars("LogNormal", median=median, sigma=sigma)
        if c["median"] is not None and not c["median"] > 0:
            raise invalid("LogNormal", {"median": self.median}, "median must be > 0")
        if c["sigma"] is not None and not c["sigma"] >= 0:
            raise invalid(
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
        return {"log_normal": {"median": plain(self.median), "sigma": plain(self.sigma)}}


#: Config name -> (class, argument names), for ``distribution_from_config``.
DISTRIBUTIONS: dict[str, tuple[type, tuple[str, ...]]] = {
    "fixed": (Fixed, ("value",)),
    "normal": (Normal, ("mean", "std")),
    "uniform": (Uniform, ("low", "high")),
    "truncated_normal": (TruncatedNormal, ("mean", "std", "low", "high")),
    "log_normal": (LogNormal, ("median", "sigma")),
}


def scaled(dist: AbstractDistribution, factor: float) -> AbstractDistribution:
    """The distribution of ``factor * x`` for ``x ~ dist``, ``factor > 0`` (a unit change).

    Used at the edges only, e.g. degrees in a TOML file -> radians inside.
    """
    if isinstance(dist, Fixed):
        return Fixed(dist.value * factor)
    if isinstance(dist, Normal):
        return Normal(dist.loc * factor, dist.scale * factor)
    if isinstance(dist, Uniform):
        return Uniform(dist.low * factor, dist.high * factor)
    if isinstance(dist, TruncatedNormal):
        return TruncatedNormal(*(x * factor for x in (dist.loc, dist.scale, dist.low, dist.high)))
    if isinstance(dist, LogNormal):
        return LogNormal(dist.median * factor, dist.sigma)
    raise ValueError(f"cannot change the unit of a {type(dist).__name__}.")


def as_distribution(value, owner: str, name: str) -> AbstractDistribution:
    """A distribution argument: an ``AbstractDistribution`` or a number (``Fixed``)."""
    if isinstance(value, AbstractDistribution):
        return value
    if is_number(value) or (hasattr(value, "shape") and jnp.shape(value) == ()):
        return Fixed(value)
    raise ValueError(
        f"{owner}({name}=...) must be a distribution (Fixed, Normal, Uniform, TruncatedNormal, "
        f"LogNormal) or a number; got {type(value).__name__}."
    )


def describe(dist: AbstractDistribution) -> str:
    """``Normal(mean=100.0, std=10.0)``: a distribution for an error message."""
    try:
        ((_, args),) = dist.to_config().items()
    except _TRACED:
        return f"{type(dist).__name__}(<traced>)"
    return f"{type(dist).__name__}({', '.join(f'{k}={v!r}' for k, v in args.items())})"


def support_or_none(dist: AbstractDistribution) -> tuple[float, float] | None:
    """``dist.support()``, or ``None`` for traced parameters."""
    try:
        return dist.support()
    except _TRACED:
        return None


def require_positive_support(dist: AbstractDistribution, owner: str, name: str) -> None:
    """Trace-time check that every sample of ``dist`` is > 0 (skipped for traced parameters)."""
    support = support_or_none(dist)
    if support is not None and not support[0] > 0:
        raise ValueError(
            f"{owner}({name}={describe(dist)}) is invalid: {name} must be > 0 for every sample, "
            f"but this distribution reaches {support[0]}. Use a LogNormal, or a Uniform or "
            "TruncatedNormal with low > 0."
        )
