r"""``Sampled``: a callable ``build(**params)`` with named scalar distributions over ``params``.

Drawing rule (shared by ``Sampled`` and ``WindDistribution``): sample $i$
depends on ``(key, i)`` only. $k_i$ = ``jax.random.fold_in(key, i)`` is split
into a parameter key and a realisation key; parameter ``name`` draws from
``jax.random.fold_in(parameter_key, crc32(name))``. So samples drawn in chunks
equal those drawn at once, and a parameter's samples do not change when
another parameter is added or removed.
"""

import inspect
import zlib
from collections.abc import Callable, Mapping

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .._custom_types import Array, Scalar
from ._distributions import AbstractDistribution, as_distribution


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

    Every required parameter of ``build`` must be given and every given name
    must be a parameter of ``build`` (``ValueError`` otherwise).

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

    def __init__(self, build: Callable, /, **distributions):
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
        missing = sorted(required - set(distributions) - set(CONTEXT))
        if missing:
            raise ValueError(
                f"{owner}: build needs {', '.join(missing)}; give a distribution or a number "
                "for each."
            )
        self.build = build
        self.names = tuple(distributions)
        self.values = tuple(as_distribution(v, owner, n) for n, v in distributions.items())

    def distributions(self) -> dict[str, AbstractDistribution]:
        """``{parameter name: distribution}``, in the order given (``names``)."""
        return dict(zip(self.names, self.values, strict=True))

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
