"""Control laws from DAVE-ML (AIAA S-119) files: ``jaxaero.controls.from_daveml``.

A DAVE-ML control law (NASA's ``F16_control.dml``: stability augmentation and a three-axis
autopilot; ``F16_gnc.dml``: the same with circumnavigating guidance) is a static map from
flight state, pilot commands and mode switches to surface deflections and power lever
angle. ``DAVEMLControls`` evaluates it at every call of the controls: the flight state is
read through the model's ``outputs`` and fed in the file's units; the commands come from a
dict or a schedule.
"""

from collections.abc import Callable, Mapping

import equinox as eqx
import jax
import jax.numpy as jnp

from .._custom_types import Array, Scalar
from ..aircraft._daveml import _by_name, _load, _to_si
from ..models import SixDofInputs
from ..wind import AbstractWindField, Calm
from ._base import AbstractControls, ConstantInputs

#: S-119 standard names of the flight state the controls feed, and the quantity (SI) each is.
STATE_NAMES = {
    "altitudeMsl": "altitude",
    "altitudeMSL": "altitude",
    "equivalentAirspeed": "equivalent_airspeed",
    "trueAirspeed": "airspeed",
    "mach": "mach",
    "angleOfAttack": "alpha",
    "angleOfSideslip": "beta",
    "eulerAngle_Roll": "roll",
    "eulerAngle_Pitch": "pitch",
    "eulerAngle_Yaw": "yaw",
    "bodyAngularRate_Roll": "p",
    "bodyAngularRate_Pitch": "q",
    "bodyAngularRate_Yaw": "r",
    "geLatitude": "latitude",
    "geLongitude": "longitude",
}
#: NASA's F-16 control-law varIDs (``F16_control.dml``, ``F16_gnc.dml``), used where a file
#: gives no standard name: altitude MSL (ft), equivalent airspeed (KEAS, ``nmi_h``), α, β,
#: roll, pitch, yaw (deg), body rates (rad/s), geodetic latitude and longitude (deg).
F16_VARIDS = {
    "altMsl": "altitude",
    "Vequiv": "equivalent_airspeed",
    "alpha": "alpha",
    "beta": "beta",
    "phi": "roll",
    "theta": "pitch",
    "psi": "yaw",
    "pb": "p",
    "qb": "q",
    "rb": "r",
    "ownshipN_deg": "latitude",
    "ownshipE_deg": "longitude",
}
RATE_CHOICES = ("inertial", "air")


class DAVEMLControls(AbstractControls):
    """Controls that evaluate a DAVE-ML control law each call (see ``from_daveml``).

    Fields: ``law`` (the ``jaxaero.daveml.DAVEModel``), ``model`` (the flight model whose
    ``outputs`` give the state), ``wind`` (the field those outputs are computed with),
    ``commands`` (a dict varID → value, file units, or a callable ``(t) -> dict``);
    static: ``feeds`` (``(varID, quantity, factor SI → file unit)``), ``surfaces`` (the
    varIDs of elevator, aileron, rudder, power lever angle), ``rates``.
    """

    law: eqx.Module
    model: eqx.Module
    wind: AbstractWindField
    commands: object
    feeds: tuple = eqx.field(static=True)
    surfaces: tuple = eqx.field(static=True)
    rates: str = eqx.field(static=True)

    @property
    def breakpoints(self) -> Array | None:
        """The command schedule's breakpoints, s (``None`` for constant commands)."""
        b = getattr(self.commands, "breakpoints", None)
        return None if callable(b) else b

    def state_quantities(self, t: Scalar, state) -> dict[str, Array]:
        """The flight quantities fed to the law, SI (rad, m, m/s), by quantity name."""
        out = self.model.outputs(t, state, self.wind, ConstantInputs(self.model.default_inputs()))
        density = self.model.atmosphere(out.altitude).density
        density_0 = self.model.atmosphere(jnp.zeros_like(out.altitude)).density
        rates = out.body_rates if self.rates == "inertial" else out.aero_rates_b
        yaw, pitch, roll = (out.euler[i] for i in range(3))
        return dict(
            altitude=out.altitude,
            equivalent_airspeed=out.airspeed * jnp.sqrt(density / density_0),
            airspeed=out.airspeed,
            mach=out.mach,
            alpha=out.alpha,
            beta=out.beta,
            roll=roll,
            pitch=pitch,
            yaw=yaw,
            p=rates[0],
            q=rates[1],
            r=rates[2],
            latitude=out.latitude,
            longitude=out.longitude,
        )

    def law_inputs(self, t: Scalar, state) -> dict[str, Array]:
        """Every input of the law, by varID, in the file's units."""
        values = self.state_quantities(t, state)
        fed = {v: values[q] * factor for v, q, factor in self.feeds}
        commands = self.commands(t) if callable(self.commands) else self.commands
        defaults = {k: jnp.asarray(v) for k, v in self.law.defaults.items()}
        return {**defaults, **commands, **fed}

    def inputs_from(self, law_inputs: Mapping[str, Array]) -> SixDofInputs:
        """``SixDofInputs`` (rad, throttle 0 … 1) from the law evaluated at ``law_inputs``
        (every input by varID, file units, as ``law_inputs`` returns them): for controls
        that feed the law something of their own, e.g. a navigator's position in another
        frame."""
        ids = self.surfaces
        out = self.law(dict(law_inputs), outputs=ids)
        el, ail, rdr, pwr = (out[v] * _to_si(self.law, v) for v in ids)
        return SixDofInputs(elevator=el, aileron=ail, rudder=rdr, throttle=pwr)

    def __call__(self, t: Scalar, state) -> SixDofInputs:
        """``SixDofInputs`` (rad, throttle 0 … 1) from the law at time ``t`` and ``state``."""
        return self.inputs_from(self.law_inputs(t, state))


def from_daveml(
    path,
    model,
    *,
    commands: Mapping[str, float] | Callable | None = None,
    wind: AbstractWindField | None = None,
    rates: str = "inertial",
) -> DAVEMLControls:
    """Controls from a DAVE-ML control-law or guidance file, evaluated at every call.

    The law is a static map (NASA's F-16 laws have no integrator states) from flight state,
    pilot commands and mode switches to ``elevatorDeflection``, ``aileronDeflection``,
    ``rudderDeflection`` (deg in the F-16 files) and ``powerLeverAngle`` (pct). Each call
    reads the state through ``model.outputs(t, state, wind, neutral inputs)`` (only
    state-derived quantities are used) and feeds, by S-119 standard name (``STATE_NAMES``)
    or, for the F-16 files' inputs, by varID (``F16_VARIDS``), converted from SI to the
    units each variable declares:

    - altitude MSL: the geodetic height ``Outputs.altitude``;
    - equivalent airspeed ``V_E = V_A √(ρ/ρ₀)`` (KEAS for ``nmi_h``), ρ₀ the model
      atmosphere's density at zero altitude;
    - α, β, the body's Euler angles (yaw ψ, pitch θ, roll φ), geodetic latitude and longitude;
    - body rates ``p, q, r``: with ``rates="inertial"`` (default) ``ω^IB_B``, what gyros
      measure and what NASA's references report (``bodyAngularRateWrtEi``); with
      ``rates="air"`` the rotation relative to the air mass (``Outputs.aero_rates_b``;
      ``ω^EB_B`` in still air). They differ by the Earth's rate, 7.3e-5 rad/s.

    Air data (α, β, V_A) are the model's for ``wind`` (default calm): for
    ``SixDofSequential`` they are state variables, so the law sees the real air data in any
    wind; for ``SixDofReference`` pass the flight's wind here to feed air-relative data.

    The outputs are returned as ``SixDofInputs``: deflections converted to rad (the F-16
    files' signs, trailing edge down, left roll, trailing edge left, are jaxaero's: positive
    elevator pitches nose down, positive aileron rolls left, positive rudder yaws left) and
    throttle = power lever angle / 100 % (the DAVE-ML F-16 engine's 0 … 1).

    **Arguments:**

    - ``path``: the DAVE-ML file (or a ``jaxaero.daveml.DAVEModel``).
    - ``model``: the 6-DoF flight model flown (its ``outputs`` and ``atmosphere`` are used).
    - ``commands``: values, in the file's units, for the law's other inputs by varID
      (``F16_control.dml``: ``throttle``, ``longStk``, ``latStk``, ``pedal``, ``sasOn``,
      ``apOn``, ``keasCmd``, ``altCmd``, ``latOffset``, ``baseChiCmd``, ``throttleTrim``,
      ``longStkTrim``; ``F16_gnc.dml``: the same with ``circlePoleSW``, 1 round the North
      Pole, 0 round 0°N 180°, instead of ``latOffset`` and ``baseChiCmd``, which its
      navigator computes from the latitude and longitude fed, the longitude in
      (−180°, 180°]): a dict of constants, or a callable ``(t) -> dict``
      such as ``jaxaero.controls.Schedule(times, {varID: values})`` (whose
      ``breakpoints`` become the controls'). Inputs not given take the file's
      ``initialValue``; a command without one must be given.
    - ``wind``: the wind field for the air data of ``model.outputs`` (default calm).
    - ``rates``: ``"inertial"`` or ``"air"`` (above).

    **Returns:** a ``DAVEMLControls`` (an ``AbstractControls``).

    **Raises:** ``ValueError`` naming the file for an unknown command varID, a state input
    jaxaero cannot feed, a missing command, or a file without the four outputs.

    Example::

        law = ja.controls.from_daveml("F16_control.dml", model, commands=dict(
            sasOn=1.0, apOn=0.0, throttle=0.0, longStk=0.0, latStk=0.0, pedal=0.0,
            keasCmd=287.8, altCmd=10013.0, latOffset=0.0, baseChiCmd=45.0))
    """
    law = _load(path, "path")
    if law is None:
        raise ValueError("controls.from_daveml needs a DAVE-ML file path.")
    if rates not in RATE_CHOICES:
        raise ValueError(
            f"controls.from_daveml: rates must be one of {RATE_CHOICES}; got {rates!r}."
        )
    if not hasattr(model, "outputs") or not hasattr(model, "atmosphere"):
        raise ValueError("controls.from_daveml(path, model): model must be a jaxaero 6-DoF model.")
    surfaces = []
    for name in ("elevatorDeflection", "aileronDeflection", "rudderDeflection", "powerLeverAngle"):
        var_id = _by_name(law, name)
        if var_id is None:
            raise ValueError(f"{law.file!r} gives no {name}; a control law must output it.")
        _to_si(law, var_id)
        surfaces.append(var_id)
    feeds, free = [], []
    for var_id in law.inputs:
        name = law.names.get(var_id, "")
        quantity = STATE_NAMES.get(name) or F16_VARIDS.get(var_id)
        if quantity is None:
            free.append(var_id)
        else:
            feeds.append((var_id, quantity, 1.0 / _to_si(law, var_id)))
    wind = Calm() if wind is None else wind
    commands = {} if commands is None else commands
    if callable(commands):
        shapes = jax.eval_shape(commands, jnp.asarray(0.0))
        keys = set(shapes)
        bad = sorted(k for k, v in shapes.items() if getattr(v, "shape", None) != ())
        if bad:
            raise ValueError(
                f"controls.from_daveml({law.file!r}): commands(t) must give one scalar per "
                f"varID; not scalar: {', '.join(map(repr, bad))} (in a Schedule, give each "
                "varID's values as one array, not a list)."
            )
    elif isinstance(commands, Mapping):
        keys = set(commands)
        commands = {k: jnp.asarray(v, dtype=float) for k, v in commands.items()}
    else:
        raise ValueError(
            f"controls.from_daveml({law.file!r}): commands must be a dict varID -> value or a "
            f"callable (t) -> dict; got {type(commands).__name__}."
        )
    unknown = sorted(k for k in keys if k not in free)
    if unknown:
        fed = [v for v, _, _ in feeds]
        raise ValueError(
            f"controls.from_daveml: {law.file!r} has no command input "
            f"{', '.join(map(repr, unknown))}; its commands are {', '.join(free)} "
            f"(fed from the state: {', '.join(fed)})."
        )
    missing = [v for v in free if v not in keys and v not in law.defaults]
    if missing:
        listed = ", ".join(
            f"{v!r} ({law.names.get(v)}, {law.units.get(v) or 'nd'})" for v in missing
        )
        raise ValueError(
            f"controls.from_daveml: {law.file!r} needs commands={{...}} for {listed} "
            "(the file gives them no initialValue)."
        )
    return DAVEMLControls(law, model, wind, commands, tuple(feeds), tuple(surfaces), rates)
