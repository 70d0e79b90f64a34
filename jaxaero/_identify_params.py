"""Which numbers ``identify`` may fit, and how they are substituted into a model.

Parameters are named: the fields of the aircraft's ``LinearAero`` (``Cm_alpha``,
``Cl_p``, …; for a ``TabulatedAero`` those of its ``linear`` part that it uses),
the scalar ``Aircraft`` fields (``mass``, ``reference_area``, ``span``,
``chord``), the inertia components ``Ixx``, ``Iyy``, ``Izz``, ``Ixz`` (kg m²,
kept symmetric), the steady wind ``wind_north``, ``wind_east``, ``wind_down``
(m/s, with ``estimate_wind=True``) and the initial-state offsets
``initial_<signal>`` (with ``estimate_initial_state=True``). Every other number of
the model is held fixed; values are put in with ``equinox.tree_at``, so the
fitted model is an ordinary model.
"""

import equinox as eqx
import jax.numpy as jnp

from .aircraft import Aircraft, LinearAero, TabulatedAero

LINEAR_AERO_NAMES = (
    "CL0",
    "CL_alpha",
    "CL_q",
    "CL_de",
    "CD0",
    "CD_k",
    "CY_beta",
    "CY_p",
    "CY_r",
    "CY_dr",
    "Cl_beta",
    "Cl_p",
    "Cl_r",
    "Cl_da",
    "Cl_dr",
    "Cm0",
    "Cm_alpha",
    "Cm_q",
    "Cm_de",
    "Cn_beta",
    "Cn_p",
    "Cn_r",
    "Cn_da",
    "Cn_dr",
)
# TabulatedAero ignores these terms of its ``linear`` part (they are in its tables).
_TABULATED_IGNORED = ("CL0", "CL_alpha", "CD0", "CD_k", "Cm0", "Cm_alpha")
AIRCRAFT_NAMES = ("mass", "reference_area", "span", "chord")
INERTIA_NAMES = {"Ixx": (0, 0), "Iyy": (1, 1), "Izz": (2, 2), "Ixz": (0, 2)}
WIND_NAMES = ("wind_north", "wind_east", "wind_down")
# Initial-state signals that may be offset (``initial_<name>``), with the scale (SI) used to
# normalise them for the solver.
INITIAL_STATE_SCALES = {
    "airspeed": 1.0,
    "alpha": 0.01,
    "beta": 0.01,
    "p": 0.01,
    "q": 0.01,
    "r": 0.01,
    "roll": 0.01,
    "pitch": 0.01,
    "yaw": 0.01,
}


def aero_names(aircraft: Aircraft) -> tuple[str, ...]:
    """The aerodynamic parameter names ``identify`` can fit for this aircraft."""
    if isinstance(aircraft.aero, LinearAero):
        return LINEAR_AERO_NAMES
    if isinstance(aircraft.aero, TabulatedAero):
        return tuple(n for n in LINEAR_AERO_NAMES if n not in _TABULATED_IGNORED)
    return ()


def model_names(aircraft: Aircraft) -> tuple[str, ...]:
    """Every model (not wind, not initial-state) parameter name allowed for this aircraft."""
    names = aero_names(aircraft) + AIRCRAFT_NAMES
    if aircraft.inertia is not None:
        names = names + tuple(INERTIA_NAMES)
    return names


def _linear(aircraft: Aircraft) -> LinearAero:
    aero = aircraft.aero
    return aero.linear if isinstance(aero, TabulatedAero) else aero


def get_value(aircraft: Aircraft, name: str):
    """The current value of the model parameter ``name``."""
    if name in INERTIA_NAMES:
        i, j = INERTIA_NAMES[name]
        return aircraft.inertia[i, j]
    if name in AIRCRAFT_NAMES:
        return getattr(aircraft, name)
    return getattr(_linear(aircraft), name)


def substitute(aircraft: Aircraft, names, values) -> Aircraft:
    """``aircraft`` with the model parameters ``names`` set to ``values`` (``eqx.tree_at``)."""
    for name, value in zip(names, values, strict=True):
        if name in INERTIA_NAMES:
            i, j = INERTIA_NAMES[name]
            inertia = jnp.asarray(aircraft.inertia).astype(jnp.result_type(value, float))
            inertia = inertia.at[i, j].set(value).at[j, i].set(value)
            aircraft = eqx.tree_at(lambda a: a.inertia, aircraft, inertia)
        elif name in AIRCRAFT_NAMES:
            aircraft = eqx.tree_at(lambda a, n=name: getattr(a, n), aircraft, jnp.asarray(value))
        elif isinstance(aircraft.aero, TabulatedAero):
            aircraft = eqx.tree_at(
                lambda a, n=name: getattr(a.aero.linear, n), aircraft, jnp.asarray(value)
            )
        else:
            aircraft = eqx.tree_at(
                lambda a, n=name: getattr(a.aero, n), aircraft, jnp.asarray(value)
            )
    return aircraft


def scale_of(name: str, value: float) -> float:
    """A typical magnitude of parameter ``name`` (its start value, floored), for normalisation."""
    if name.startswith("initial_"):
        return INITIAL_STATE_SCALES[name.removeprefix("initial_").split("_log")[0]]
    if name in WIND_NAMES:
        return 1.0
    floor = 1e-2 if name in LINEAR_AERO_NAMES else 1e-6
    return max(abs(float(value)), floor)
