r"""Distributions over wind fields (or any pytree), for Monte Carlo sweeps.

- Scalar distributions (``Fixed``, ``Normal``, ``Uniform``,
  ``TruncatedNormal``, ``LogNormal``): ``sample(key, shape)``, ``mean()``,
  ``std()``, ``to_config()``.
- ``Sampled(build, **distributions)``: a callable ``build(**params)`` (a wind
  field's constructor, or any function returning a pytree) with a
  distribution per parameter; ``names``, ``means()``, ``scales()``,
  ``sample_parameters``, ``sample(key, n)``. Any ``jaxaero.wind`` field, also
  one added later, is sampled this way with no sampling code of its own.
- ``SteadyWind``, ``Shear``, ``Gust``, ``Downburst``, ``Turbulence``: the
  built-in families, constructors returning ``Sampled``.
- ``WindDistribution(**families)``: named ``Sampled`` wind families, their
  fields summed; what ``jaxaero.sweep`` samples.

Units are the library's: SI and **radians** (the steady wind's direction,
where it comes from, is ``direction_rad``, so sensitivities are per radian).
Degrees appear only in the TOML (``[wind.steady] direction``). Each parameter
carries its unit as a CF string (``units()``: ``"m s-1"``, ``"rad"``; ``""``
unknown) and a description (``long_names()``), which sweeps write to their
result files; ``Polar`` marks a (speed, direction) pair, whose direction is
circular, so that sweeps rank the vector's components instead.

Sample ``i`` depends on ``(key, i)`` only: ``k_i = jax.random.fold_in(key, i)``
is split into a parameter key and a realisation key, and each parameter draws
from ``jax.random.fold_in(parameter_key, crc32(name))``. So samples drawn in
chunks equal those drawn at once, and a parameter's samples do not change
when another family is added or removed.

Example::

    dist = jaxaero.sampling.WindDistribution.default()
    params = dist.sample_parameters(key, 1000)       # {"wind_speed": (1000,), ...}
    keys = dist.sample_keys(key, 1000)               # turbulence realisations
    wind = jax.vmap(dist.field)(params, keys)        # == dist.sample(key, 1000)
    # sensitivities: jax.jacfwd(lambda p: outcome(dist.field(p, keys[0])))(params_0)
"""

from ._distributions import DISTRIBUTIONS as DISTRIBUTIONS
from ._distributions import AbstractDistribution as AbstractDistribution
from ._distributions import Fixed as Fixed
from ._distributions import LogNormal as LogNormal
from ._distributions import Normal as Normal
from ._distributions import TruncatedNormal as TruncatedNormal
from ._distributions import Uniform as Uniform
from ._families import Downburst as Downburst
from ._families import Gust as Gust
from ._families import Shear as Shear
from ._families import SteadyWind as SteadyWind
from ._families import Turbulence as Turbulence
from ._sampled import Polar as Polar
from ._sampled import Sampled as Sampled
from ._toml import distribution_from_config as distribution_from_config
from ._units import check_units as check_units
from ._wind_distribution import WindDistribution as WindDistribution
