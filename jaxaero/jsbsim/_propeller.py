"""JSBSim's propeller (``FGPropeller``), fixed pitch, driven by an engine's power: the
equations are in ``jaxaero.jsbsim._piston``'s docstring."""

from __future__ import annotations

import math

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from .._frames import cross3
from ._aerodynamics import structural_to_body
from ._functions import Table, _increasing
from ._xml import Node, convert, fail, number, numbers, triplet

_PROPELLER_NUMBERS = {  # element -> (field, unit, default)
    "ixx": ("ixx", "SLUG*FT2", 0.0),
    "diameter": ("diameter_ft", "FT", 0.0),
    "gearratio": ("gear_ratio", "", 1.0),
    "ct_factor": ("ct_factor", "", 1.0),
    "cp_factor": ("cp_factor", "", 1.0),
}
#: ``sense`` and ``p_factor`` inside a propeller file are not read: JSBSim reads them from
#: the aircraft's ``<thruster>`` (the propeller element's parent) only.
_PROPELLER_IGNORED = frozenset(
    {"numblades", "minpitch", "maxpitch", "minrpm", "maxrpm", "constspeed", "reversepitch",
     "sense", "p_factor"}
)  # fmt: skip


def _value(node: Node, unit: str) -> float:
    """``node``'s number in ``unit``: JSBSim's own conversion where `convert` knows it, else
    the unit must be ``unit`` (or absent)."""
    given = node.attrib.get("unit", "").strip().upper()
    if unit in ("FT", "SLUG*FT2", "IN"):
        return convert(number(node), node, unit)
    if given and given != unit:
        raise fail(node, f"unit={given!r} is not supported here yet; give it in {unit}.")
    return number(node)


def _internal_table(node: Node) -> Table:
    """A propeller's or engine's ``<table type="internal">`` with one column of values
    (``FGTable``: linear interpolation, clamped at the ends)."""
    data = node.find("tableData")
    if data is None:
        raise fail(node, "has no <tableData>.")
    lines = [line.split() for line in data.inner_text().splitlines() if line.strip()]
    if any(len(line) != 2 for line in lines):
        raise fail(
            data,
            "a table of more than one column (a variable-pitch propeller's) is not supported "
            "yet; rows must be 'breakpoint value'.",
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
    """A fixed-pitch ``propeller`` thruster: its tables, inertia and geometry."""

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
    sense_multiplier: float = eqx.field(static=True, default=1.0)

    def _local_velocity(self, inp):
        """The air velocity at the propeller in its axes (ft/s; ``mTᵀ (v + ω × r)``)."""
        uvw = jnp.stack([inp[f"velocities/{a}-aero-fps"] for a in "uvw"])
        pqr = jnp.stack([inp[f"velocities/{a}-aero-rad_sec"] for a in "pqr"])
        return self.axes_b.T @ (uvw + cross3(pqr, self.location_b_ft))

    def power_required(self, rpm_p, inp):
        """The power (ft lbf/s) the propeller absorbs at ``rpm_p`` (for ``rpm_p`` above 0.6,
        where ``FGPropeller``'s low-RPM guards do not act)."""
        vel = self._local_velocity(inp)[0]
        rps = jnp.maximum(rpm_p / 60.0, 0.01)
        d = self.diameter_ft
        tip_mach = jnp.sqrt((rps * d * math.pi) ** 2 + vel**2) / inp["atmosphere/a-fps"]
        cp = self.c_power.lookup([vel / (d * rps)]) * self.cp_factor
        cp = cp * _lookup(self.cp_mach, tip_mach)
        return cp * rps**3 * d**5 * inp["atmosphere/rho-slugs_ft3"]

    def calculate(self, rpm_p, power, inp) -> dict:
        """``FGPropeller::Calculate`` at propeller RPM ``rpm_p`` with the engine's ``power``
        (ft lbf/s): thrust (lbf), induced velocity, advance ratio …, the body-axis force and
        moment about the c.g., and ``rpm_rate`` (RPM/s)."""
        local = self._local_velocity(inp)
        pqr_i = jnp.stack([inp[f"velocities/{a}i-rad_sec"] for a in "pqr"])
        vel = local[0]
        rho = inp["atmosphere/rho-slugs_ft3"]
        d = self.diameter_ft
        rps = rpm_p / 60.0
        tip_mach = jnp.sqrt((rps * d * math.pi) ** 2 + vel**2) / inp["atmosphere/a-fps"]
        advance = jnp.where(rps > 0.01, vel / (d * jnp.where(rps > 0.01, rps, 1.0)), vel / d)
        ct = self.c_thrust.lookup([advance]) * self.ct_factor * _lookup(self.ct_mach, tip_mach)
        thrust = ct * rps**2 * d**4 * rho
        cp = self.c_power.lookup([advance]) * self.cp_factor * _lookup(self.cp_mach, tip_mach)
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
            "force_b": force,
            "moment_b": moment,
            "rpm_rate": rpm_rate,
        }


def parse_propeller(document: Node, thruster: Node, cg_in) -> Propeller:
    """A ``<propeller>`` document and its aircraft's ``<thruster>`` element (location,
    orientation, ``sense``, ``p_factor``; ``FGPropeller``'s constructor)."""
    pitches = [document.find(t) for t in ("minpitch", "maxpitch")]
    low, high = (0.0 if p is None else number(p) for p in pitches)
    if low != high:
        raise fail(
            pitches[0] if pitches[0] is not None else pitches[1],
            "variable-pitch and constant-speed propellers (minpitch != maxpitch) are not "
            "supported yet by jaxaero.jsbsim (only fixed pitch).",
        )
    values, tables = {}, {}
    for child in document.children:
        tag = child.tag
        if tag in _PROPELLER_NUMBERS:
            field, unit, _ = _PROPELLER_NUMBERS[tag]
            values[field] = _value(child, unit)
        elif tag == "table":
            name = child.attrib.get("name", "")
            if name not in ("C_THRUST", "C_POWER", "CT_MACH", "CP_MACH"):
                raise fail(child, f"a propeller table {name!r} is not one JSBSim knows.")
            tables[name] = _internal_table(child)
        elif tag not in _PROPELLER_IGNORED and tag not in ("documentation", "description"):
            raise fail(child, f"<{tag}> in a <propeller> is not supported yet.")
    for name in ("C_THRUST", "C_POWER"):
        if name not in tables:
            raise fail(document, "a propeller needs C_THRUST and C_POWER tables (JSBSim's too).")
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
    return Propeller(
        c_thrust=tables["C_THRUST"],
        c_power=tables["C_POWER"],
        ct_mach=tables.get("CT_MACH"),
        cp_mach=tables.get("CP_MACH"),
        sense=jnp.asarray(1.0 if sense is None or number(sense) >= 0 else -1.0),
        p_factor=jnp.asarray(pf),
        location_b_ft=jnp.asarray(structural_to_body(triplet(location, "IN"), cg_in)),
        axes_b=jnp.asarray(_orientation(thruster.find("orient"))),
        sense_multiplier=-1.0 if version is not None and float(version) > 1.0 else 1.0,
        **{k: jnp.asarray(v) for k, v in numbers_.items()},
    )
