"""diffrax result codes as integers (stored per sample) and names (shown to users)."""

import json

import diffrax
import jax.numpy as jnp

from .._custom_types import Array

# diffrax has no public way between a result and an integer: ``diffrax.RESULTS`` is an
# equinox ``Enumeration`` whose items keep their code in the private ``_value`` field and
# whose names, in code order, are the keys of the private ``_name_to_item``. Both are read
# here only, with fallbacks (a plain integer passes through; an unknown code prints as
# "code N"), so that a diffrax release that renames them breaks names, not sweeps.


def _names() -> list[str]:
    return list(getattr(diffrax.RESULTS, "_name_to_item", {}))


def result_code(result) -> Array:
    """The integer code (int32) of a diffrax result, e.g. ``Trajectory.result``; 0 = success."""
    return jnp.asarray(getattr(result, "_value", result), jnp.int32)


def result_name(code: int) -> str:
    """The diffrax result name of an integer result code (``0`` → ``"successful"``)."""
    names = _names()
    code = int(code)
    return names[code] if 0 <= code < len(names) else f"code {code}"


def codes_json() -> str:
    """Every code and its name, as JSON (the ``codes`` attribute of a sweep's ``result``)."""
    return json.dumps(dict(enumerate(_names())))
