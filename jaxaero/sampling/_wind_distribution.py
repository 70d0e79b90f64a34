r"""``WindDistribution``: named ``Sampled`` wind families, their fields summed.

Sample $i$ uses $k_i$ = ``jax.random.fold_in(key, i)`` only (see
``jaxaero.sampling.Sampled``). A family's parameter ``p`` is named
``<family>_<p>`` (``gust_amplitude``; the steady wind's are ``wind_speed``,
``wind_direction``, ``wind_down``), the names of sweeps saved before issue 13.
"""

import math
from collections.abc import Mapping
from typing import Any

import equinox as eqx
import jax
import jax.numpy as jnp

from .._custom_types import Array, Scalar
from ..wind import AbstractWindField, Calm, Constant
from ._distributions import AbstractDistribution, Fixed, Normal, Uniform
from ._families import FAMILIES, Gust, Shear, SteadyWind, Turbulence
from ._sampled import (
    Polar,
    Sampled,
    check_n,
    draw,
    draw_keys,
    draw_parameters,
    moments,
    name_tag,
    sample_keys_of,
)
from ._toml import wind_from_config, wind_to_config

#: The built-in families, in the order their fields are summed and their parameters listed.
ORDER = ("steady", "shear", "gust", "downburst", "turbulence")
_PREFIX = {"steady": "wind"}
_CONSTRUCTOR = {
    "steady": "SteadyWind",
    "shear": "Shear",
    "gust": "Gust",
    "downburst": "Downburst",
    "turbulence": "Turbulence",
}


def parameter_name(family: str, parameter: str) -> str:
    """The sweep's name of ``parameter`` of the family named ``family`` (``gust_length``)."""
    return f"{_PREFIX.get(family, family)}_{parameter}"


class WindDistribution(eqx.Module):
    r"""A distribution over wind fields: the sum of named ``Sampled`` wind families.

    **Arguments:** ``**families``: ``name=Sampled(...)`` (``None`` leaves a
    family out). The built-in names and constructors are ``steady=SteadyWind``,
    ``shear=Shear``, ``gust=Gust``, ``downburst=Downburst``,
    ``turbulence=Turbulence``; any other name takes any ``Sampled`` whose
    ``build`` returns a ``jaxaero.wind.AbstractWindField``, e.g.
    ``WindDistribution(steady=SteadyWind(...), vortex=Sampled(MyVortex, ...))``.

    Fields are summed in the order steady, shear, gust, downburst, turbulence,
    then the other names as given; parameters are listed in the same order.
    A family whose ``build`` takes ``key`` draws a realisation: the family
    named ``turbulence`` gets the sample's realisation key, any other name
    ``jax.random.fold_in(key, crc32(name))``. A ``build`` taking
    ``advection_n`` gets the sample's steady wind (the sum of the ``Constant``
    fields of the families without it), so frozen turbulence is advected with it.
    """

    # Tuples, not a dict: JAX sorts dict keys when it rebuilds a pytree; the order is the
    # order of the fields in the sum and of the parameter names.
    family_names: tuple[str, ...] = eqx.field(static=True)
    family_values: tuple[Sampled, ...]

    def __init__(self, **families: Sampled | None):
        given = {k: v for k, v in families.items() if v is not None}
        for name, item in given.items():
            expected = _CONSTRUCTOR.get(name)
            family = FAMILIES.get(type(item.build)) if isinstance(item, Sampled) else None
            if not isinstance(item, Sampled) or (expected and family not in (None, name)):
                what = f"a jaxaero.sampling.{expected}(...), " if expected else ""
                got = _CONSTRUCTOR[family] if family else type(item).__name__
                raise ValueError(
                    f"WindDistribution({name}=...) must be {what}a jaxaero.sampling.Sampled or "
                    f"None; got {got}."
                )
        ordered = {k: given[k] for k in ORDER if k in given}
        ordered |= {k: v for k, v in given.items() if k not in ORDER}
        self.family_names, self.family_values = tuple(ordered), tuple(ordered.values())
        seen: dict[str, str] = {}
        for family, item in self.families.items():
            for p in item.names:
                full = parameter_name(family, p)
                if full in seen:
                    raise ValueError(
                        f"WindDistribution: {family}.{p} and {seen[full]} are both named {full}; "
                        "rename one family."
                    )
                seen[full] = f"{family}.{p}"
        for pair in self.polar():
            for full in pair.components:
                if full in seen:
                    raise ValueError(
                        f"WindDistribution: the component {full} of the polar pair "
                        f"({pair.magnitude}, {pair.direction}) is also the name of "
                        f"{seen[full]}; rename one."
                    )
                seen[full] = f"a component of ({pair.magnitude}, {pair.direction})"

    @property
    def families(self) -> dict[str, Sampled]:
        """The families that are given, ``{"steady": Sampled(...), ...}``, in a fixed order."""
        return dict(zip(self.family_names, self.family_values, strict=True))

    def components(self) -> dict[str, Sampled]:
        """The families that are given (as ``families``)."""
        return self.families

    def distributions(self) -> dict[str, AbstractDistribution]:
        """``{parameter name: distribution}`` over all families, in the order of ``names``."""
        return {
            parameter_name(family, p): d
            for family, item in self.families.items()
            for p, d in item.distributions().items()
        }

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
        n = check_n(n, "WindDistribution")
        return draw_parameters(self.distributions(), key, n, jnp.asarray(start))

    def sample_keys(self, key, n: int, start=0) -> Array:
        """Realisation keys of samples ``start, ..., start + n - 1`` (leading axis n)."""
        return draw_keys(key, check_n(n, "WindDistribution"), jnp.asarray(start))[1]

    def field(self, params: Mapping[str, Scalar], key=None) -> AbstractWindField:
        """The wind field of one sample.

        **Arguments:**

        - ``params``: ``{name: scalar}`` for every name in ``names`` (extra keys
          are ignored); pure JAX, so ``jax.jacfwd`` / ``jax.vmap`` over it work.
        - ``key``: the sample's realisation key (``sample_keys``); needed only
          with a random family (turbulence).

        **Returns:** an ``AbstractWindField`` (``Calm`` if no family is given).
        """
        missing = [n for n in self.names if n not in params]
        if missing:
            raise ValueError(
                f"WindDistribution.field: params is missing {', '.join(missing)}; it needs every "
                f"name in WindDistribution.names ({', '.join(self.names)})."
            )

        def build(family, item, **context):
            own = {p: params[parameter_name(family, p)] for p in item.names}
            if item.takes("key") and key is None:
                raise ValueError(
                    f"WindDistribution.field(params, key): the {family} family draws a random "
                    "realisation and needs the sample's key (sample_keys gives one per sample)."
                )
            if key is not None and family != "turbulence":
                key_f = jax.random.fold_in(key, name_tag(family))
            else:
                key_f = key
            field = item(own, key_f, **context)
            if not isinstance(field, AbstractWindField):
                raise ValueError(
                    f"WindDistribution: the {family} family's build returned a "
                    f"{type(field).__name__}, not a jaxaero.wind field (AbstractWindField)."
                )
            return field

        fields = {
            f: build(f, item) for f, item in self.families.items() if not item.takes("advection_n")
        }
        steady = [w.velocity_n for w in fields.values() if isinstance(w, Constant)]
        advection = sum(steady[1:], steady[0]) if steady else jnp.zeros(3)
        for f, item in self.families.items():
            if f not in fields:
                fields[f] = build(f, item, advection_n=advection)
        ordered = [fields[f] for f in self.families]
        if not ordered:
            return Calm()
        return sum(ordered[1:], ordered[0])

    def sample(self, key, n: int) -> AbstractWindField:
        """``n`` wind fields, batched (every leaf has leading axis ``n``), reproducible from key.

        Equal to ``jax.vmap(self.field)(self.sample_parameters(key, n), self.sample_keys(key, n))``.
        """
        return _draw_fields(self, key, check_n(n, "WindDistribution"))

    def means(self) -> dict[str, float]:
        """The mean of each parameter's distribution."""
        return moments(self.distributions())[0]

    def scales(self) -> dict[str, float]:
        """The standard deviation of each parameter's distribution (0 for ``Fixed``)."""
        return moments(self.distributions())[1]

    def units(self) -> dict[str, str]:
        """The unit of each parameter (``"m s-1"``, ``"rad"``; ``""`` where unknown)."""
        return {
            parameter_name(family, p): u
            for family, item in self.families.items()
            for p, u in item.units().items()
        }

    def long_names(self) -> dict[str, str]:
        """A description of each parameter (its name where its family gives none)."""
        return {
            parameter_name(family, p): (text if text != p else parameter_name(family, p))
            for family, item in self.families.items()
            for p, text in item.long_names().items()
        }

    def polar(self) -> tuple[Polar, ...]:
        """The ``Polar`` pairs of every family, with the names sweeps use (``wind_north``)."""
        return tuple(
            pair.renamed(lambda name, family=family: parameter_name(family, name))
            for family, item in self.families.items()
            for pair in item.polar()
        )

    def to_config(self) -> dict:
        """Plain Python (TOML-serialisable): ``{"steady": {...}, "gust": {...}, ...}``.

        The dict that goes under ``[wind]``; inverse ``from_config``. Fixed
        parameters are written as bare numbers, the steady wind's direction in
        degrees. A family built from your own callable is described (its
        build's name and distributions) but cannot be read back.
        """
        return wind_to_config(self)

    @classmethod
    def from_config(cls, cfg: Mapping[str, Any], where: str = "wind") -> "WindDistribution":
        """The distribution described by ``cfg`` (the dict under ``[wind]``).

        Each key (``steady``, ``shear``, ``gust``, ``downburst``, ``turbulence``)
        is a table of that family's constructor arguments (``steady.direction``
        in degrees); distributions are numbers or one-key tables (see
        ``distribution_from_config``). Raises ``ValueError`` naming the key
        path, e.g. ``wind.gust.lenght: unknown key; allowed: amplitude, length,
        ...; did you mean 'length'?``.
        """
        return wind_from_config(cls, cfg, where)

    @classmethod
    def default(cls) -> "WindDistribution":
        """The built-in scenario environment: a maneuver from the origin at 1000 m, north at 90 m/s.

        - steady wind: speed uniform 0–8 m/s, from a direction uniform 0–2π rad;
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
            steady=SteadyWind(Uniform(0.0, 8.0), direction_rad=Uniform(0.0, 2.0 * math.pi)),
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


@eqx.filter_jit
def _draw_fields(dist: WindDistribution, key, n: int) -> AbstractWindField:
    start = jnp.asarray(0)
    params = draw(dist.distributions(), key, n, start)
    return jax.vmap(dist.field)(params, sample_keys_of(key, n, start)[1])
