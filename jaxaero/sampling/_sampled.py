r"""``Sampled``: a callable ``build(**params)`` with named scalar distributions over ``params``.

Drawing rule (shared by ``Sampled`` and ``WindDistribution``): sample $i$
depends on ``(key, i)`` only. $k_i$ = ``jax.random.fold_in(key, i)`` is split
into a parameter key and a realisation key; parameter ``name`` draws from
``jax.random.fold_in(parameter_key, crc32(name))``. So samples drawn in chunks
equal those drawn at once, and a parameter's samples do not change when
another parameter is added or removed.
"""

import dataclasses
import inspect
import zlib
from collections.abc import Callable, Mapping, Sequence

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .._custom_types import Array, Scalar
from ._distributions import AbstractDistribution, as_distribution
from ._units import UNKNOWN, check_units


def name_tag(name: str) -> int:
    """A stable 31-bit integer per parameter name, for ``jax.random.fold_in``."""
    return zlib.crc32(name.encode()) & 0x7FFFFFFF


def check_n(n, owner: str) -> int:
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 0:
        raise ValueError(
            f"{owner}: n must be a non-negative Python int (static under jit); got {n!r}."
        )
    return int(n)


def sample_keys_of(key, n: int, start) -> tuple[Array, Array]:
    """Parameter and realisation keys of samples ``start .. start + n - 1``.

    ``jax.random.split(jax.random.fold_in(key, i))`` for each global index ``i``.
    """
    indices = start + jnp.arange(n, dtype=jnp.result_type(start, int))
    keys = jax.vmap(lambda i: jax.random.split(jax.random.fold_in(key, i)))(indices)
    return keys[:, 0], keys[:, 1]


draw_keys = eqx.filter_jit(sample_keys_of)


def draw(distributions: Mapping[str, AbstractDistribution], key, n: int, start):
    parameter_keys, _ = sample_keys_of(key, n, start)

    def one(k):
        return {
            name: d.sample(jax.random.fold_in(k, name_tag(name)))
            for name, d in distributions.items()
        }

    return jax.vmap(one)(parameter_keys)


# Compiled, also when called outside jit, so that eager and jitted draws give the same bits.
draw_parameters = eqx.filter_jit(draw)


def moments(distributions: Mapping[str, AbstractDistribution]) -> tuple[dict, dict]:
    """``({name: mean}, {name: std})`` as Python floats."""
    means = {name: float(d.mean()) for name, d in distributions.items()}
    return means, {name: float(d.std()) for name, d in distributions.items()}


def _accepts(build: Callable) -> tuple[set[str], set[str], bool]:
    """``(keyword parameters, required ones, takes **kwargs)`` of ``build``'s signature."""
    try:
        signature = inspect.signature(build)
    except (TypeError, ValueError):  # builtins without a signature: accept anything
        return set(), set(), True
    kinds = (inspect.Parameter.POSITIONAL_OR_KEYWORD, inspect.Parameter.KEYWORD_ONLY)
    names = {p.name for p in signature.parameters.values() if p.kind in kinds}
    required = {
        p.name
        for p in signature.parameters.values()
        if p.kind in kinds and p.default is inspect.Parameter.empty
    }
    var = any(p.kind is inspect.Parameter.VAR_KEYWORD for p in signature.parameters.values())
    return names, required, var


#: Keywords ``Sampled`` passes to ``build`` itself when its signature has them.
CONTEXT = ("key", "advection_n")
#: Keywords of ``Sampled`` itself (metadata), which therefore cannot name a parameter.
METADATA = ("units", "long_names", "polar")


@dataclasses.dataclass(frozen=True)
class Polar:
    r"""Two sampled parameters that are the polar coordinates of a horizontal vector.

    The vector's components are
    $$c_1 = s\,r\cos\theta,\qquad c_2 = s\,r\sin\theta,$$
    $r$ the parameter ``magnitude``, $\theta$ the parameter ``direction`` in radians
    from the first component towards the second (clockwise from north for the default
    ``("north", "east")``), $s = -1$ if ``blows_from`` (the meteorological convention:
    the direction the wind comes from) else $+1$.

    ``direction`` is thereby marked **circular** ($\theta$ and $\theta + 2\pi$ are one
    vector): a derivative with respect to it, times its standard deviation, ranks
    nothing. ``jaxaero.sweep`` results rank the components instead
    (``rank_sensitivities``): by the chain rule
    $\partial o/\partial(c_1, c_2) = \partial o/\partial(r, \theta)\,J^{-1}$,
    $J = \partial(c_1, c_2)/\partial(r, \theta)$, undefined (NaN) where $r = 0$.

    **Arguments:**

    - ``magnitude``, ``direction``: names of two parameters of the same ``Sampled``.
    - ``components``: names of $c_1, c_2$ (not parameter names); in a
      ``WindDistribution`` they are prefixed like parameters (``wind_north``).
    - ``blows_from``: the sign convention above (default ``True``).
    - ``long_name``: what the vector is, e.g. ``"steady wind velocity"``.
    - ``labels``: the components' words in their long names (default: ``components``
      as first given, so that a prefixed pair still says "north").
    """

    magnitude: str
    direction: str
    components: tuple[str, str] = ("north", "east")
    blows_from: bool = True
    long_name: str = ""
    labels: tuple[str, str] | None = None

    @property
    def sign(self) -> float:
        """$s$: −1 if ``blows_from`` else +1."""
        return -1.0 if self.blows_from else 1.0

    def component_long_names(self) -> tuple[str, str]:
        """``("steady wind velocity, north component", ...)``."""
        what = self.long_name or f"vector ({self.magnitude}, {self.direction})"
        return tuple(f"{what}, {c} component" for c in (self.labels or self.components))

    def renamed(self, rename: Callable[[str], str]) -> "Polar":
        """The same pair with every name passed through ``rename`` (a family's prefix)."""
        return dataclasses.replace(
            self,
            magnitude=rename(self.magnitude),
            direction=rename(self.direction),
            components=tuple(rename(c) for c in self.components),
            labels=tuple(self.labels or self.components),
        )


def _polar_pairs(polar, owner: str, names: Sequence[str]) -> tuple[Polar, ...]:
    """``polar=`` as a tuple of checked ``Polar``."""
    pairs = (polar,) if isinstance(polar, Polar) else tuple(polar or ())
    used: set[str] = set()
    for pair in pairs:
        if not isinstance(pair, Polar):
            raise ValueError(
                f"{owner}: polar must be a jaxaero.sampling.Polar or a sequence of them; got "
                f"{type(pair).__name__}."
            )
        for name in (pair.magnitude, pair.direction):
            if name not in names:
                raise ValueError(
                    f"{owner}: Polar names {name!r}, which is not one of its parameters "
                    f"({', '.join(names)})."
                )
        comps = tuple(pair.components)
        if len(comps) != 2 or not all(isinstance(c, str) and c.isidentifier() for c in comps):
            raise ValueError(
                f"{owner}: Polar(components=...) must be two names such as ('north', 'east'); "
                f"got {pair.components!r}."
            )
        clash = {pair.magnitude, pair.direction, *comps} & used or set(comps) & set(names)
        if pair.magnitude == pair.direction or comps[0] == comps[1] or clash:
            raise ValueError(
                f"{owner}: the Polar pairs' names must differ from each other and their "
                f"components from the parameters' names; got {pair}."
            )
        used |= {pair.magnitude, pair.direction, *comps}
    return tuple(dataclasses.replace(p, components=tuple(p.components)) for p in pairs)


def _per_name(mapping, owner: str, argument: str, names: Sequence[str]) -> dict:
    if mapping is None:
        return {}
    if not isinstance(mapping, Mapping):
        raise ValueError(
            f"{owner}: {argument} must be a dict parameter name -> string; got "
            f"{type(mapping).__name__}."
        )
    unknown = sorted(set(mapping) - set(names))
    if unknown:
        raise ValueError(
            f"{owner}: {argument} names {', '.join(unknown)}, which are not parameters "
            f"({', '.join(names)})."
        )
    return dict(mapping)


class Sampled(eqx.Module):
    r"""Named scalar distributions over the keyword arguments of a callable ``build``.

    ``Sampled(build, **distributions)``: one sample is ``build(**params)`` with
    ``params[name]`` drawn from ``distributions[name]``. ``build`` returns a
    wind field (``jaxaero.wind.AbstractWindField``), or any pytree (a model
    parameter, an aircraft, ...); as a pure function of the parameters it can
    be vmapped and differentiated (``jax.jacfwd`` gives per-parameter
    sensitivities).

    **Arguments:**

    - ``build``: a callable taking the parameters as keywords; it may also
      take ``key`` (a PRNG key selecting a random realisation, e.g. frozen
      turbulence) and, inside a ``WindDistribution``, ``advection_n`` (the
      sample's steady wind, m/s NED, to advect a frozen pattern with). Class
      constructors work: ``Sampled(jaxaero.wind.Downburst, ...)``. An
      ``equinox.Module`` with a ``__call__`` compares by value (two equal
      ``Sampled`` are then equal and compile once); a lambda compares by
      identity.
    - ``**distributions``: ``name=distribution`` per parameter of ``build``
      (``Fixed``, ``Normal``, ``Uniform``, ``TruncatedNormal``, ``LogNormal``);
      a number becomes ``Fixed``. Units are the library's: SI and radians.
    - ``units``: optional ``{name: unit}``, written as CF does (``"m s-1"``, ``"rad"``,
      ``"1"`` dimensionless; see ``jaxaero.sampling.check_units``); a parameter left
      out has unknown units (``""``). A sweep writes them, and the units of every
      sensitivity, into its result file.
    - ``long_names``: optional ``{name: description}`` (``"gust amplitude"``), the
      ``long_name`` a sweep writes and its plots show.
    - ``polar``: a ``Polar`` (or several) naming two parameters that are the polar
      coordinates of a vector, e.g. a wind's speed and direction: the direction is
      circular, and sweeps rank the sensitivity to the vector's components instead.
      Its direction has units ``"rad"``.

    Every required parameter of ``build`` must be given and every given name
    must be a parameter of ``build`` (``ValueError`` otherwise); ``key``,
    ``advection_n``, ``units``, ``long_names`` and ``polar`` are reserved.

    Example (a family that has no sampling code of its own)::

        shear = Sampled(
            lambda north, east: jaxaero.wind.LinearShear(
                jnp.zeros(3), jnp.stack([north, east, 0.0 * north]), 1000.0
            ),
            north=Normal(0.0, 0.005),
            east=0.0,
        )
        shear.names                     # ("north", "east")
        shear.sample(key, 100)          # 100 LinearShear fields, batched
    """

    build: Callable
    # Tuples, not a dict: JAX sorts dict keys when it rebuilds a pytree, and the order of
    # the names is part of the interface (the sweep's parameter axis).
    names: tuple[str, ...] = eqx.field(static=True)
    values: tuple[AbstractDistribution, ...]
    # Metadata (static, so that equal families still compare equal and compile once).
    parameter_units: tuple[str, ...] = eqx.field(static=True)
    parameter_long_names: tuple[str, ...] = eqx.field(static=True)
    polar_pairs: tuple[Polar, ...] = eqx.field(static=True)

    def __init__(self, build: Callable, /, *, units=None, long_names=None, polar=None,
                 **distributions):  # fmt: skip
        if not callable(build):
            raise ValueError(
                f"Sampled(build, ...): build must be callable (a function or a class taking the "
                f"parameters as keywords); got {type(build).__name__}."
            )
        owner = f"Sampled({getattr(build, '__name__', type(build).__name__)})"
        names, required, var = _accepts(build)
        for name in distributions:
            if name in CONTEXT:
                raise ValueError(f"{owner}: {name!r} is reserved (passed by the sampler).")
            if not var and name not in names:
                raise ValueError(
                    f"{owner}: {name!r} is not a parameter of build; it takes "
                    f"{', '.join(sorted(names - set(CONTEXT))) or 'none'}."
                )
        reserved = sorted(required & set(METADATA))
        if reserved:
            raise ValueError(
                f"{owner}: build needs {', '.join(reserved)}, a keyword Sampled keeps for its "
                "metadata; wrap build in a function whose parameter has another name."
            )
        missing = sorted(required - set(distributions) - set(CONTEXT))
        if missing:
            raise ValueError(
                f"{owner}: build needs {', '.join(missing)}; give a distribution or a number "
                "for each."
            )
        self.build = build
        self.names = tuple(distributions)
        self.values = tuple(as_distribution(v, owner, n) for n, v in distributions.items())
        self.polar_pairs = _polar_pairs(polar, owner, self.names)
        units = _per_name(units, owner, "units", self.names)
        for pair in self.polar_pairs:
            if units.setdefault(pair.direction, "rad") != "rad":
                raise ValueError(
                    f"{owner}: {pair.direction!r} is the direction of a Polar pair, so its "
                    f"units are 'rad' (radians); got {units[pair.direction]!r}."
                )
        self.parameter_units = tuple(
            check_units(units.get(n, UNKNOWN), f"{owner}: units of {n!r}") for n in self.names
        )
        long_names = _per_name(long_names, owner, "long_names", self.names)
        for name, text in long_names.items():
            if not isinstance(text, str):
                raise ValueError(
                    f"{owner}: long_names[{name!r}] must be a string; got {type(text).__name__}."
                )
        self.parameter_long_names = tuple(long_names.get(n, "") for n in self.names)

    def distributions(self) -> dict[str, AbstractDistribution]:
        """``{parameter name: distribution}``, in the order given (``names``)."""
        return dict(zip(self.names, self.values, strict=True))

    def units(self) -> dict[str, str]:
        """``{parameter name: unit}`` (``"m s-1"``; ``""`` where unknown), in ``names`` order."""
        return dict(zip(self.names, self.parameter_units, strict=True))

    def long_names(self) -> dict[str, str]:
        """``{parameter name: description}``; the name itself where none was given."""
        return {n: t or n for n, t in zip(self.names, self.parameter_long_names, strict=True)}

    def polar(self) -> tuple[Polar, ...]:
        """The ``Polar`` pairs among the parameters (their directions are circular)."""
        return self.polar_pairs

    def takes(self, keyword: str) -> bool:
        """Whether ``build`` takes the keyword ``keyword`` (``"key"``, ``"advection_n"``)."""
        return keyword in _accepts(self.build)[0]

    def means(self) -> dict[str, float]:
        """The mean of each parameter's distribution."""
        return moments(self.distributions())[0]

    def scales(self) -> dict[str, float]:
        """The standard deviation of each parameter's distribution (0 for ``Fixed``)."""
        return moments(self.distributions())[1]

    def __call__(self, params: Mapping[str, Scalar], key=None, **context):
        """The object of one sample: ``build(**params)`` (plus ``key`` and other context).

        **Arguments:**

        - ``params``: ``{name: scalar}`` for every name in ``names`` (extra keys
          are ignored).
        - ``key``: the realisation key (``sample_keys``); required if ``build``
          takes ``key``.
        - ``**context``: e.g. ``advection_n``, passed on only if ``build`` takes it.
        """
        missing = [n for n in self.names if n not in params]
        if missing:
            raise ValueError(
                f"Sampled: params is missing {', '.join(missing)}; it needs every name in "
                f"names ({', '.join(self.names)})."
            )
        kwargs = {n: params[n] for n in self.names}
        if self.takes("key"):
            if key is None:
                raise ValueError(
                    "Sampled: this build draws a random realisation and needs a PRNG key "
                    "(sample_keys gives one per sample)."
                )
            kwargs["key"] = key
        kwargs.update({k: v for k, v in context.items() if self.takes(k)})
        return self.build(**kwargs)

    def sample_parameters(self, key, n: int, start=0) -> dict[str, Array]:
        """``{name: array of shape (n,)}`` of samples ``start .. start + n - 1`` (see module)."""
        return draw_parameters(self.distributions(), key, check_n(n, "Sampled"), jnp.asarray(start))

    def sample_keys(self, key, n: int, start=0) -> Array:
        """Realisation keys of samples ``start .. start + n - 1`` (leading axis ``n``)."""
        return draw_keys(key, check_n(n, "Sampled"), jnp.asarray(start))[1]

    def sample(self, key, n: int):
        """``n`` samples of ``build``, batched (every leaf has leading axis ``n``).

        Equal to ``jax.vmap(self)(self.sample_parameters(key, n), self.sample_keys(key, n))``.
        """
        n = check_n(n, "Sampled")
        return jax.vmap(self)(self.sample_parameters(key, n), self.sample_keys(key, n))
