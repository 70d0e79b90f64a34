"""Result codes as integers (stored per sample) and names (shown to users).

A flight's code is diffrax's result code (``0`` = success, ``max_steps_reached``, …) or,
for a flight ended by a named termination (``Trajectory.termination``), a code of its
own after diffrax's: ``TERMINATION_BASE + termination`` (``101`` ``ground_contact``,
``102`` ``left_atmosphere``, ``103`` ``singularity``, ``104`` ``model_limit``), fixed so
that they do not move when diffrax adds results. Every nonzero code is a failure.
"""

import json

import diffrax
import jax.numpy as jnp

from .._custom_types import Array
from .._simulate import TERMINATIONS

# diffrax has no public way between a result and an integer: ``diffrax.RESULTS`` is an
# equinox ``Enumeration`` whose items keep their code in the private ``_value`` field and
# whose names, in code order, are the keys of the private ``_name_to_item``. Both are read
# here only, with fallbacks (a plain integer passes through; an unknown code prints as
# "code N"), so that a diffrax release that renames them breaks names, not sweeps.

TERMINATION_BASE = 100
"""The code of termination ``k`` (``k >= 1``) is ``TERMINATION_BASE + k``."""


def _names() -> dict[int, str]:
    names = dict(enumerate(getattr(diffrax.RESULTS, "_name_to_item", {})))
    names.update({TERMINATION_BASE + k: n for k, n in enumerate(TERMINATIONS) if k > 0})
    return names


def result_code(result) -> Array:
    """The integer code (int32) of a flight; 0 = success.

    ``result``: a ``Trajectory`` (its named termination, if any, else its diffrax result:
    what a sweep stores) or a diffrax result such as ``Trajectory.result``.
    """
    termination = getattr(result, "termination", None)
    if termination is not None:
        diffrax_code = result_code(result.result)
        return jnp.where(termination > 0, TERMINATION_BASE + termination, diffrax_code).astype(
            jnp.int32
        )
    return jnp.asarray(getattr(result, "_value", result), jnp.int32)


def result_name(code: int) -> str:
    """The name of an integer result code (``0`` → ``"successful"``, ``101`` →
    ``"ground_contact"``)."""
    return _names().get(int(code), f"code {int(code)}")


def codes_json() -> str:
    """Every code and its name, as JSON (the ``codes`` attribute of a sweep's ``result``)."""
    return json.dumps(_names())
