"""JSBSim's propeller (``FGPropeller``), driven by an engine's power: fixed pitch, variable
pitch (the blade angle from the FCS, or ``minpitch``) and constant speed (the governor's
blade angle a state); the equations are in ``jaxaero.jsbsim._piston``'s docstring."""

from __future__ import annotations

import math

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from .._frames import cross3
from ._aerodynamics import structural_to_body
from ._functions import Table, _increasing, _table_2d
from ._xml import Node, convert, fail, number, numbers, triplet

#: ``FGPropeller``'s governor holds the blade angle where the propeller turns this slowly
#: (RPM): "the oil pump does not work".
GOVERNOR_MIN_RPM = 200.0

_PROPELLER_NUMBERS = {  # element -> (field, unit, default)
    "ixx": ("ixx", "SLUG*FT2", 0.0),
    "diameter": ("diameter_ft", "FT", 0.0),
    "gearratio": ("gear_ratio", "", 1.0),
    "ct_factor": ("ct_factor", "", 1.0),
    "cp_factor": ("cp_factor", "", 1.0),
}
#: ``sense`` and ``p_factor`` inside a propeller file are not read: JSBSim reads them from
#: the aircraft's ``<thruster>`` (the propeller element's parent) only.
#: ``numblades`` is only printed; ``reversepitch`` only acts on a propeller that a turboprop
#: reverses (``FGTurboProp``), never on a piston engine's.
_PROPELLER_IGNORED = frozenset({"numblades", "reversepitch", "sense", "p_factor"})
#: The governor's and the pitch range's numbers: element -> (field, default).
_PITCH_NUMBERS = {
    "minpitch": ("min_pitch", 0.0),
    "maxpitch": ("max_pitch", 0.0),
    "minrpm": ("min_rpm", 0.0),
    "maxrpm": ("max_rpm", 0.0),
}


def _value(node: Node, unit: str) -> float:
    """``node``'s number in ``unit``: JSBSim's own conversion where `convert` knows it, else
    the unit must be ``unit`` (or absent)."""
    given = node.attrib.get("unit", "").strip().upper()
    if unit in ("FT", "SLUG*FT2", "IN"):
        return convert(number(node), node, unit)
    if given and given != unit:
        raise fail(node, f"unit={given!r} is not supported here yet; give it in {unit}.")
    return number(node)


def _internal_table(node: Node, columns: bool = False) -> Table:
    """A propeller's or engine's ``<table type="internal">`` with one column of values, or
    with ``columns`` also one of several columns (a first line of column breakpoints: a
    variable-pitch propeller's, the rows the advance ratio, the columns the blade angle);
    ``FGTable``: linear interpolation, clamped at the ends."""
    data = node.find("tableData")
    if data is None:
        raise fail(node, "has no <tableData>.")
    lines = [line.split() for line in data.inner_text().splitlines() if line.strip()]
    if columns and lines and any(len(line) != 2 for line in lines):
        return _table_2d(data, ())
    if any(len(line) != 2 for line in lines):
        raise fail(
            data,
            "a table of more than one column is not supported here; rows must be "
            "'breakpoint value'.",
        )
    values = np.array(numbers(data)).reshape(-1, 2)
    return Table((), _increasing(values[:, 0], data, "row"), None, jnp.asarray(values[:, 1]))


def _lookup(table: Table | None, key):
    return jnp.ones_like(key) if table is None else table.lookup([key])


def _orientation(node: Node | None) -> np.ndarray:
    """``FGForce::UpdateCustomTransformMatrix``: thruster axes -> body axes."""
    roll = pitch = yaw = 0.0
    if node is not None:
        angles = []
        for names in (("x", "roll"), ("y", "pitch"), ("z", "yaw")):
            child = next((c for c in (node.find(n) for n in names) if c is not None), None)
            angles.append(0.0 if child is None else convert(number(child), node, "RAD"))
        roll, pitch, yaw = angles
    cp, sp, cr, sr, cy, sy = (np.cos(pitch), np.sin(pitch), np.cos(roll), np.sin(roll),
                              np.cos(yaw), np.sin(yaw))  # fmt: skip
    return np.array(
        [
            [cp * cy, sr * sp * cy - cr * sy, cr * cy * sp + sr * sy],
            [cp * sy, sr * sp * sy + cr * cy, cr * sy * sp - sr * cy],
            [-sp, sr * cp, cr * cp],
        ]
    )


class Propeller(eqx.Module):
    """A ``propeller`` thruster: its tables, inertia, geometry and pitch range.

    ``mode`` (``FGPropeller``'s): ``"fixed"`` (``minpitch`` = ``maxpitch``: the tables of
    the advance ratio alone), ``"manual"`` (variable pitch, ``constspeed`` 0: the blade
    angle is set from outside, JSBSim's ``propulsion/engine[i]/blade-angle``) or
    ``"governed"`` (constant speed: ``maxrpm`` given, or ``constspeed`` non-zero; the blade
    angle is the governor's state, `pitch_rate`). The tables of a variable-pitch propeller
    are of the advance ratio (rows) and the blade angle (columns, degrees)."""

    c_thrust: Table
    c_power: Table
    ct_mach: Table | None
    cp_mach: Table | None
    ixx: jnp.ndarray  # slug ft²
    diameter_ft: jnp.ndarray
    gear_ratio: jnp.ndarray
    ct_factor: jnp.ndarray
    cp_factor: jnp.ndarray
    sense: jnp.ndarray  # +1 clockwise seen from the cockpit, -1 anticlockwise
    p_factor: jnp.ndarray  # in/rad
    location_b_ft: jnp.ndarray  # from the c.g., body axes
    axes_b: jnp.ndarray  # mT: thruster axes -> body axes
    min_pitch: jnp.ndarray = eqx.field(default_factory=lambda: jnp.asarray(0.0))  # deg
    max_pitch: jnp.ndarray = eqx.field(default_factory=lambda: jnp.asarray(0.0))  # deg
    min_rpm: jnp.ndarray = eqx.field(default_factory=lambda: jnp.asarray(0.0))  # governor
    max_rpm: jnp.ndarray = eqx.field(default_factory=lambda: jnp.asarray(0.0))
    sense_multiplier: float = eqx.field(static=True, default=1.0)
    mode: str = eqx.field(static=True, default="fixed")

    def blade_angle(self, pitch):
        """The blade angle the tables see (deg): ``pitch`` within ``minpitch`` …
        ``maxpitch`` (JSBSim clamps the governor's angle there each frame)."""
        return jnp.clip(pitch, self.min_pitch, self.max_pitch)

    def pitch_rate(self, rpm_p, pitch, advance):
        """The governor's blade-angle rate (deg/s; ``FGPropeller::GetPowerRequired``'s
        per-frame ``Pitch -= (RPM_req - RPM_p) dt`` as an ODE): ``RPM_p - RPM_req``,
        ``RPM_req = minrpm + (maxrpm - minrpm) advance``, 0 at or below
        `GOVERNOR_MIN_RPM` and where it would drive the angle out of its range."""
        target = self.min_rpm + (self.max_rpm - self.min_rpm) * advance
        rate = jnp.where(rpm_p > GOVERNOR_MIN_RPM, rpm_p - target, 0.0)
        held = ((pitch <= self.min_pitch) & (rate < 0)) | ((pitch >= self.max_pitch) & (rate > 0))
        return jnp.where(held, 0.0, rate)

    def _local_velocity(self, inp):
        """The air velocity at the propeller in its axes (ft/s; ``mTᵀ (v + ω × r)``)."""
        uvw = jnp.stack([inp[f"velocities/{a}-aero-fps"] for a in "uvw"])
        pqr = jnp.stack([inp[f"velocities/{a}-aero-rad_sec"] for a in "pqr"])
        return self.axes_b.T @ (uvw + cross3(pqr, self.location_b_ft))

    def _coefficients(self, advance, pitch, tip_mach):
        """``(C_T, C_P)`` with their factors and Mach tables at advance ratio ``advance``
        and blade angle ``pitch`` (deg; unused by a fixed-pitch propeller's tables)."""
        keys = [advance, self.blade_angle(pitch)]
        ct = self.c_thrust.lookup(keys) * self.ct_factor * _lookup(self.ct_mach, tip_mach)
        cp = self.c_power.lookup(keys) * self.cp_factor * _lookup(self.cp_mach, tip_mach)
        return ct, cp

    def power_required(self, rpm_p, inp, pitch):
        """The power (ft lbf/s) the propeller absorbs at ``rpm_p`` and blade angle ``pitch``
        (for ``rpm_p`` above 0.6, where ``FGPropeller``'s low-RPM guards do not act)."""
        vel = self._local_velocity(inp)[0]
        rps = jnp.maximum(rpm_p / 60.0, 0.01)
        d = self.diameter_ft
        tip_mach = jnp.sqrt((rps * d * math.pi) ** 2 + vel**2) / inp["atmosphere/a-fps"]
        _, cp = self._coefficients(vel / (d * rps), pitch, tip_mach)
        return cp * rps**3 * d**5 * inp["atmosphere/rho-slugs_ft3"]

    def calculate(self, rpm_p, power, inp, pitch) -> dict:
        """``FGPropeller::Calculate`` at propeller RPM ``rpm_p`` and blade angle ``pitch``
        (deg; the governor's after this frame's step, as JSBSim's) with the engine's
        ``power`` (ft lbf/s): thrust (lbf), induced velocity, advance ratio …, the
        body-axis force and moment about the c.g., and ``rpm_rate`` (RPM/s)."""
        local = self._local_velocity(inp)
        pqr_i = jnp.stack([inp[f"velocities/{a}i-rad_sec"] for a in "pqr"])
        vel = local[0]
        rho = inp["atmosphere/rho-slugs_ft3"]
        d = self.diameter_ft
        rps = rpm_p / 60.0
        tip_mach = jnp.sqrt((rps * d * math.pi) ** 2 + vel**2) / inp["atmosphere/a-fps"]
        advance = jnp.where(rps > 0.01, vel / (d * jnp.where(rps > 0.01, rps, 1.0)), vel / d)
        ct, cp = self._coefficients(advance, pitch, tip_mach)
        thrust = ct * rps**2 * d**4 * rho
        required = cp * jnp.maximum(rps, 0.01) ** 3 * d**5 * rho
        area = 0.25 * d * d * math.pi
        sum2 = vel * jnp.abs(vel) + 2.0 * thrust / (rho * area)
        root = jnp.sqrt(jnp.where(sum2 > 0, sum2, -sum2))
        induced = 0.5 * (-vel + jnp.where(sum2 > 0, root, -root))
        omega = rps * 2.0 * math.pi
        torque = -self.sense * power / jnp.maximum(0.01, omega)
        excess = (power - required) / jnp.where(omega > 0.01, omega, 1.0)
        rpm_rate = excess / self.ixx / (2.0 * math.pi) * 60.0
        axis = self.axes_b[:, 0]
        force = thrust * axis
        # P-factor: the thrust acts off the axis by p_factor (in/rad) x the flow angle.
        tangential2 = local[1] ** 2 + local[2] ** 2
        active = (self.p_factor > 0.0001) & (tangential2 > 1e-8)
        tangential = jnp.sqrt(jnp.where(active, tangential2, 1.0))
        angle = jnp.arctan2(tangential, vel + induced)
        factor = jnp.where(active, self.sense * self.p_factor * angle / tangential, 0.0)
        shift_b = jnp.stack([jnp.zeros_like(vel), factor * local[2], -factor * local[1]]) / 12.0
        momentum = self.ixx * omega * self.sense * self.sense_multiplier
        moment = (
            cross3(pqr_i, axis * momentum)
            + axis * torque
            + cross3(self.location_b_ft + shift_b, force)
        )
        return {
            "thrust-lbs": thrust,
            "prop-induced-velocity_fps": induced,
            "advance-ratio": advance,
            "helical-tip-Mach": tip_mach,
            "thrust-coefficient": ct,
            "propeller-power-ftlbps": required,
            "propeller-torque-ftlb": torque,
            "blade-angle": self.blade_angle(pitch),
            "force_b": force,
            "moment_b": moment,
            "rpm_rate": rpm_rate,
        }


def _pitch_mode(document: Node, values: dict) -> str:
    """``FGPropeller``'s mode: fixed where ``minpitch`` = ``maxpitch``; else constant speed
    where ``maxrpm`` is given, unless ``constspeed`` (an integer) says otherwise."""
    low, high = values["min_pitch"], values["max_pitch"]
    if low == high:
        return "fixed"
    if low > high:
        where = document.find("minpitch")
        raise fail(
            document if where is None else where,
            f"<minpitch> ({low}) must be below <maxpitch> ({high}).",
        )
    governed = document.find("maxrpm") is not None
    flag = document.find("constspeed")
    if flag is not None:
        governed = int(number(flag)) != 0
    return "governed" if governed else "manual"


def parse_propeller(document: Node, thruster: Node, cg_in) -> Propeller:
    """A ``<propeller>`` document and its aircraft's ``<thruster>`` element (location,
    orientation, ``sense``, ``p_factor``; ``FGPropeller``'s constructor)."""
    values, tables, pitch = {}, {}, {}
    for child in document.children:
        tag = child.tag
        if tag in _PROPELLER_NUMBERS:
            field, unit, _ = _PROPELLER_NUMBERS[tag]
            values[field] = _value(child, unit)
        elif tag in _PITCH_NUMBERS:
            pitch[_PITCH_NUMBERS[tag][0]] = number(child)
        elif tag == "constspeed":
            number(child)  # read by _pitch_mode
        elif tag == "table":
            name = child.attrib.get("name", "")
            if name not in ("C_THRUST", "C_POWER", "CT_MACH", "CP_MACH"):
                raise fail(child, f"a propeller table {name!r} is not one JSBSim knows.")
            tables[name] = (_internal_table(child, columns=name in ("C_THRUST", "C_POWER")),
                            child)  # fmt: skip
        elif tag not in _PROPELLER_IGNORED and tag not in ("documentation", "description"):
            raise fail(child, f"<{tag}> in a <propeller> is not supported yet.")
    for name in ("C_THRUST", "C_POWER"):
        if name not in tables:
            raise fail(document, "a propeller needs C_THRUST and C_POWER tables (JSBSim's too).")
    pitch = {f: pitch.get(f, d) for f, d in _PITCH_NUMBERS.values()}
    mode = _pitch_mode(document, pitch)
    for name in ("C_THRUST", "C_POWER"):
        table, node = tables[name]
        if mode == "fixed" and table.columns is not None:
            raise fail(
                node,
                "a table of blade-angle columns on a fixed-pitch propeller (minpitch = "
                "maxpitch): JSBSim looks it up by the advance ratio alone; give one column.",
            )
    location = thruster.find("location")
    if location is None:
        raise fail(thruster, "a <thruster> needs a <location>.")
    for child in thruster.children:
        if child.tag not in ("location", "orient", "sense", "p_factor", "documentation"):
            raise fail(child, f"<{child.tag}> in a propeller's <thruster> is not supported yet.")
    sense = thruster.find("sense")
    p_factor = thruster.find("p_factor")
    pf = 0.0 if p_factor is None else number(p_factor)
    if pf < 0:
        raise fail(p_factor, "the P-factor must not be negative (JSBSim's too).")
    version = document.attrib.get("version")
    numbers_ = {f: values.get(f, d) for f, _, d in _PROPELLER_NUMBERS.values()}
    numbers_["ixx"] = max(numbers_["ixx"], 1e-6)
    numbers_["diameter_ft"] = max(numbers_["diameter_ft"], 0.001)
    numbers_["gear_ratio"] = max(numbers_["gear_ratio"], 0.001)
    numbers_.update(pitch)
    return Propeller(
        c_thrust=tables["C_THRUST"][0],
        c_power=tables["C_POWER"][0],
        ct_mach=tables["CT_MACH"][0] if "CT_MACH" in tables else None,
        cp_mach=tables["CP_MACH"][0] if "CP_MACH" in tables else None,
        sense=jnp.asarray(1.0 if sense is None or number(sense) >= 0 else -1.0),
        p_factor=jnp.asarray(pf),
        location_b_ft=jnp.asarray(structural_to_body(triplet(location, "IN"), cg_in)),
        axes_b=jnp.asarray(_orientation(thruster.find("orient"))),
        sense_multiplier=-1.0 if version is not None and float(version) > 1.0 else 1.0,
        mode=mode,
        **{k: jnp.asarray(float(v)) for k, v in numbers_.items()},
    )
