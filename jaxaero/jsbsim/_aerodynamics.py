"""A JSBSim ``<aerodynamics>`` section and the mass balance it is moved to the c.g. with.

Forces and moments in JSBSim's units (lbf, lbf ft) from its property values, as
``FGAerodynamics::Run``; mass properties as ``FGMassBalance`` (lbs, in, slug ft²).
"""

from __future__ import annotations

import math

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from .._frames import cross3, dcm_b_abar, matvec3, sincos
from ..aircraft._aero import AbstractAero
from ._functions import Environment, Function
from ._parse import Parsed, aircraft_file, parse

G_FT = 32.174049  # ft/s², JSBSim's slugtolb
#: The native force axes the wind-axis lift needs, per axis system (index 0, 1, 2).
_LIFT_AXES = {"wind": (2,), "body": (0, 2), "axial": (0, 2)}
_AXIS_NAMES = {
    "wind": ("DRAG", "SIDE", "LIFT"),
    "body": ("X", "Y", "Z"),
    "axial": ("AXIAL", "SIDE", "NORMAL"),
}


def structural_to_body(r_in, cg_in) -> np.ndarray:
    """A structural-frame point (in; x aft, y right, z up) relative to the c.g. in body axes
    (ft; x forward, y right, z down): JSBSim's ``FGMassBalance::StructuralToBody``."""
    r, c = np.asarray(r_in, float), np.asarray(cg_in, float)
    return np.array([c[0] - r[0], r[1] - c[1], c[2] - r[2]]) / 12.0


def _point_inertia(mass_slug, r_in, cg_in) -> np.ndarray:
    v = structural_to_body(r_in, cg_in)
    return mass_slug * (np.dot(v, v) * np.eye(3) - np.outer(v, v))


def mass_properties(p: Parsed):
    """Weight (lbs), c.g. (in, structural frame) and inertia about it (slug ft², body axes),
    as ``FGMassBalance::Run``: empty aircraft, point masses and tanks at their contents."""
    items = [(p.empty_weight, p.empty_cg, p.empty_inertia)]
    items += [(w, r, j) for w, r, j in p.point_masses]
    items += [(w, r, np.diag(j)) for w, r, j in p.tanks]
    weight = sum(w for w, _, _ in items)
    if not weight > 0:
        raise ValueError(f"{p.file!r}: the aircraft weighs {weight} lbs; <emptywt> must be > 0.")
    cg = sum(w * np.asarray(r) for w, r, _ in items) / weight
    inertia = sum(j + _point_inertia(w / G_FT, r, cg) for w, r, j in items)
    return weight, cg, inertia


def _sum(functions, env, zero):
    return sum((f(env) for f in functions), zero)


def air_data_properties(alpha, beta, qbar, vt, mach, area, span, chord) -> dict:
    """JSBSim's air-data properties from α, β (rad), q̄ (psf), the airspeed (ft/s), Mach
    and the wing's area, span and chord (ft², ft)."""
    sa, ca = sincos(alpha)
    sb, cb = sincos(beta)
    return {
        "aero/alpha-rad": alpha,
        "aero/beta-rad": beta,
        "aero/alpha-deg": alpha * (180.0 / math.pi),
        "aero/beta-deg": beta * (180.0 / math.pi),
        "aero/mag-beta-rad": jnp.abs(beta),
        "aero/qbar-psf": qbar,
        "aero/qbar-area": qbar * area,
        "aero/bi2vel": span / (2.0 * vt),
        "aero/ci2vel": chord / (2.0 * vt),
        "velocities/vt-fps": vt,
        "velocities/mach": mach,
        "velocities/u-aero-fps": vt * ca * cb,
        "velocities/v-aero-fps": vt * sb,
        "velocities/w-aero-fps": vt * sa * cb,
    }


class Aerodynamics(AbstractAero):
    """A JSBSim ``<aerodynamics>`` section: forces and moments from the file's functions.

    ``aero(properties)`` evaluates it for a dict of JSBSim property values (its units:
    ``aero/qbar-psf`` …; every name of ``reads`` is needed) and returns the body-axis force
    (lbf) and the moment about the c.g. (lbf ft), as JSBSim's ``forces/fb[xyz]-aero-lbs``
    and ``moments/[lmn]-aero-lbsft``: ``DRAG, SIDE, LIFT`` act along the wind axes
    (``F_B = M_BĀ(α, β) (−D, Y, −L)``), ``X, Y, Z`` along the body axes, ``AXIAL, SIDE,
    NORMAL`` as ``(−A, Y, −N)``; ``ROLL, PITCH, YAW`` are body moments about the
    aerodynamic reference point ``AERORP``, moved to the c.g. as
    ``M_cg = M_rp + r_rp × F`` (``r_rp`` the reference point from the c.g.,
    ``FGAerodynamics::Run``, with ``aero_ref_pt_shift_x`` if any); functions with
    ``apply_at_cg="true"`` add their force at the c.g. Every number of the file is a float
    leaf. ``fcs`` holds the flight-control definitions of a loaded model (empty from
    `aerodynamics`), ``metrics`` the file's ``metrics/`` properties, ``neutral`` the model's
    inputs at their defaults (for ``wind_axis_coefficients``).

    ``aero/cl-squared`` (``cl_squared``: the functions read it), where not given, is the
    square of this evaluation's lift coefficient ``L/(q̄ S_w)``, ``L`` the wind-axis lift of
    the force functions at the reference point and at the c.g. (`evaluate_forces`): the
    lift axes are evaluated first, and must not read it (``load`` refuses that loop).
    JSBSim uses the lift of the last frame, and keeps the last value while q̄ ≤ 1 psf
    (here 0 at q̄ = 0).
    """

    functions: dict
    forces: tuple
    forces_at_cg: tuple
    moments: tuple
    rp_body_ft: jnp.ndarray
    chord_ft: jnp.ndarray
    rp_shift: Function | None
    force_frame: str = eqx.field(static=True)
    reads: frozenset = eqx.field(static=True)
    metrics: dict = eqx.field(default_factory=dict)
    fcs: dict = eqx.field(default_factory=dict)
    neutral: tuple = eqx.field(static=True, default=())
    cl_squared: bool = eqx.field(static=True, default=False)

    def wind_axis_coefficients(self, alpha, beta, mach):
        """``(C_D, C_Y, C_L)`` at ``alpha``, ``beta`` (rad) and ``mach`` in a neutral state:
        no rotation, the inputs at their defaults (controls neutral), sea level (US76:
        speed of sound 1116.45 ft/s, ρ 0.0023769 slug/ft³), any other property the file
        reads 0. What ``jaxaero.trim`` uses for its diagnostics (lift slope, stall speed);
        the flight itself uses the full state."""
        alpha, beta, mach = (jnp.asarray(x) for x in (alpha, beta, mach))
        vt = jnp.maximum(mach * 1116.45, 1.0)
        qbar = 0.5 * 0.0023769 * vt**2
        area = self.metrics.get("metrics/Sw-sqft", jnp.ones(()))
        span = self.metrics.get("metrics/bw-ft", jnp.ones(()))
        chord = self.metrics.get("metrics/cbarw-ft", jnp.ones(()))
        zero = jnp.zeros_like(alpha)
        props = {name: zero for name in self.reads if name != "aero/cl-squared"}
        props.update({k: jnp.asarray(v, alpha.dtype) for k, v in self.neutral})
        props.update(self.metrics)
        props.update(air_data_properties(alpha, beta, qbar, vt, mach, area, span, chord))
        props.update(
            {
                "aero/h_b-cg-ft": jnp.full_like(alpha, 1e3),
                "aero/h_b-mac-ft": jnp.full_like(alpha, 1e3),
                "atmosphere/rho-slugs_ft3": jnp.full_like(alpha, 0.0023769),
            }
        )
        force, _ = self.evaluate(Environment(props, {**self.functions, **self.fcs}))
        wind = matvec3(dcm_b_abar(alpha, beta).T, force) / (qbar * area)
        return -wind[0], wind[1], -wind[2]

    @property
    def has_moments(self) -> bool:
        return True

    def lift_functions(self) -> dict:
        """The force functions the wind-axis lift is the sum of (``aero/cl-squared``):
        those of ``LIFT`` in wind axes, of ``X, Z`` (``AXIAL, NORMAL``) in body axes, with
        their ``apply_at_cg`` ones; keyed by a label naming axis and function."""
        names = _AXIS_NAMES[self.force_frame]
        out = {}
        for i in _LIFT_AXES[self.force_frame]:
            for group in (self.forces, self.forces_at_cg):
                for f in group[i]:
                    out[f"the {names[i]} function {f.name or '(unnamed)'!r}"] = f
        return out

    def evaluate_forces(self, env: Environment):
        """The force at the reference point and the force applied at the c.g., body axes
        (lbf). The axes the lift sums (`lift_functions`) are evaluated first; then, where
        the functions read it (``cl_squared``) and ``env`` was not given it,
        ``aero/cl-squared`` is set to ``(L/(q̄ S_w))²`` of that lift
        (0 where ``q̄ S_w = 0``) before the other axes, which may read it."""
        zero = jnp.zeros(())
        first = _LIFT_AXES[self.force_frame]
        order = first + tuple(i for i in range(3) if i not in first)
        native, at_cg = [zero] * 3, [zero] * 3
        for k, i in enumerate(order):
            if k == len(first) and self.cl_squared and "aero/cl-squared" not in env.values:
                env.values["aero/cl-squared"] = self._cl_squared(env, native, at_cg)
            native[i] = _sum(self.forces[i], env, zero)
            at_cg[i] = _sum(self.forces_at_cg[i], env, zero) if self.forces_at_cg[i] else zero
        return self._to_body(jnp.stack(native), env), self._to_body(jnp.stack(at_cg), env)

    def _cl_squared(self, env, native, at_cg):
        """JSBSim's ``aero/cl-squared`` from this evaluation's lift (``FGAerodynamics::Run``
        uses ``vFw(eLift)`` of the last frame: the wind-axis lift of the total aerodynamic
        force, at-c.g. functions included)."""
        if self.force_frame == "wind":
            lift = native[2] + at_cg[2]
        else:
            sign = -1.0 if self.force_frame == "axial" else 1.0  # (−A, Y, −N) in body axes
            fx, fz = sign * (native[0] + at_cg[0]), sign * (native[2] + at_cg[2])
            sa, ca = sincos(env.get("aero/alpha-rad"))
            lift = sa * fx - ca * fz  # −(M_ĀB F_B)_z: the wind z axis is (−sin α, 0, cos α)_B
        qs = env.get("aero/qbar-psf") * self.metrics["metrics/Sw-sqft"]
        ok = qs != 0
        cl = jnp.where(ok, lift / jnp.where(ok, qs, 1.0), 0.0)
        return cl * cl

    def _to_body(self, f, env):
        if self.force_frame == "body":
            return f
        if self.force_frame == "axial":
            return jnp.stack([-f[0], f[1], -f[2]])
        wind = jnp.stack([-f[0], f[1], -f[2]])
        return matvec3(dcm_b_abar(env.get("aero/alpha-rad"), env.get("aero/beta-rad")), wind)

    def evaluate_moments(self, env: Environment, force_rp_b):
        """The moment about the c.g. (lbf ft, body axes) with the force at the reference
        point ``force_rp_b`` (lbf, from `evaluate_forces`)."""
        zero = jnp.zeros(())
        arm = self.rp_body_ft
        if self.rp_shift is not None:
            arm = arm - jnp.stack([self.rp_shift(env) * self.chord_ft, zero, zero])
        native = jnp.stack([_sum(g, env, zero) for g in self.moments])
        return native + cross3(arm, force_rp_b)

    def evaluate(self, env: Environment):
        """``(force_b, moment_b)`` in lbf and lbf ft (see the class) with ``env``: the
        forces (`evaluate_forces`), then the moments."""
        force_rp, force_cg = self.evaluate_forces(env)
        return force_rp + force_cg, self.evaluate_moments(env, force_rp)

    def __call__(self, properties: dict):
        need = set(self.reads)
        if self.cl_squared and "aero/cl-squared" not in properties:  # from the lift
            need = (need - {"aero/cl-squared"}) | {"aero/qbar-psf", "aero/alpha-rad"}
        missing = sorted(need - set(properties))
        if missing:
            raise ValueError(f"Aerodynamics: give values for {', '.join(missing)}.")
        return self.evaluate(Environment(properties, self.functions))


def _all_functions(p: Parsed) -> dict:
    out = dict(p.functions)
    unnamed = [f for group in (*p.forces, *p.forces_at_cg, *p.moments) for f in group if not f.name]
    for i, f in enumerate(unnamed):
        out[f"<unnamed aerodynamic function {i}>"] = f
    if p.rp_shift is not None:
        out[p.rp_shift.name] = p.rp_shift
    return out


def external_reads(definitions: dict) -> dict:
    """Property name -> first ``Property`` read of it that no definition provides."""
    out = {}
    for d in definitions.values():
        for prop in d.reads():
            if prop.name not in definitions and prop.name not in out:
                out[prop.name] = prop
    return out


def build_aerodynamics(p: Parsed, cg_in) -> Aerodynamics:
    functions = _all_functions(p)
    return Aerodynamics(
        functions=functions,
        forces=p.forces,
        forces_at_cg=p.forces_at_cg,
        moments=p.moments,
        rp_body_ft=jnp.asarray(structural_to_body(p.metrics["AERORP"], cg_in)),
        chord_ft=jnp.asarray(p.metrics["cbarw"]),
        rp_shift=p.rp_shift,
        metrics={k: jnp.asarray(v) for k, v in metrics_properties(p).items()},
        force_frame=p.force_frame,
        reads=frozenset(external_reads(functions))
        | ({"aero/alpha-rad", "aero/beta-rad"} if p.force_frame == "wind" else set()),
        cl_squared="aero/cl-squared" in external_reads(functions),
    )


def aerodynamics(name_or_path, *, root=None) -> Aerodynamics:
    """The aerodynamics of a JSBSim aircraft alone, as a function of JSBSim properties.

    For checking the function graph against JSBSim along its own flight (no integration):
    ``aero = ja.jsbsim.aerodynamics("f16")``, then ``aero({n: fdm[n] for n in aero.reads})``
    gives ``forces/fb[xyz]-aero-lbs`` and ``moments/[lmn]-aero-lbsft``. The moment
    reference is the c.g. of the loaded aircraft (empty, point masses, tanks at their
    initial contents). ``name_or_path``, ``root``: as ``load``. Engines, ground reactions
    and the FCS are not read (their properties are inputs in ``reads``).
    """
    p = parse(aircraft_file(name_or_path, root), root, aerodynamics_only=True)
    _, cg, _ = mass_properties(p)
    return build_aerodynamics(p, cg)


def mass_properties_of(name_or_path, *, root=None) -> dict:
    """Mass properties of a JSBSim aircraft as ``FGMassBalance`` computes them at load:
    ``weight`` (lbs), ``cg`` (in, structural frame: x aft, y right, z up), ``inertia``
    (slug ft², body axes, about that c.g.), from the empty aircraft, its point masses and
    its tanks at their initial contents. ``name_or_path``, ``root``: as ``load``."""
    p = parse(aircraft_file(name_or_path, root), root, aerodynamics_only=True)
    weight, cg, inertia = mass_properties(p)
    return {"weight": weight, "cg": cg, "inertia": inertia}


def metrics_properties(p: Parsed) -> dict:
    """JSBSim's ``metrics/`` properties of the file (``FGAircraft::bind``)."""
    m = p.metrics
    out = {
        "metrics/Sw-sqft": m["Sw"],
        "metrics/bw-ft": m["bw"],
        "metrics/cbarw-ft": m["cbarw"],
        "metrics/iw-rad": m["iw"],
        "metrics/iw-deg": m["iw"] * 180.0 / math.pi,
        "metrics/Sh-sqft": m["Sh"],
        "metrics/lh-ft": m["lh"],
        "metrics/Sv-sqft": m["Sv"],
        "metrics/lv-ft": m["lv"],
    }
    if m["cbarw"] > 0 and m["Sw"] > 0:
        out["metrics/lh-norm"] = m["lh"] / m["cbarw"]
        out["metrics/vbarh-norm"] = m["Sh"] * m["lh"] / (m["cbarw"] * m["Sw"])
    if m["bw"] > 0 and m["Sw"] > 0:
        out["metrics/lv-norm"] = m["lv"] / m["bw"]
        out["metrics/vbarv-norm"] = m["Sv"] * m["lv"] / (m["bw"] * m["Sw"])
    return out
