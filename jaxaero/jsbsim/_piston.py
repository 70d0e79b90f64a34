"""JSBSim's piston engine (``FGPiston``) with its propeller (``FGPropeller``), running, in
continuous time.

State per engine ``i``: ``x = (RPM_p, MAP)``, the propeller's RPM and the manifold
pressure (Pa, JSBSim's ``TMAP``; the engine RPM is ``N = RPM_p g``, ``g`` the gear ratio),
and with a constant-speed propeller ``x = (RPM_p, MAP, β)``, β the governor's blade angle
(deg, ``propulsion/engine[i]/blade-angle``).

**Manifold pressure** (``FGPiston::doMAP``, unboosted): the throttle ``T``
(``fcs/throttle-pos-norm[i]``) and the mean piston speed ``S = N s/360`` (ft/s, ``s`` the
stroke in inches) set the impedances ``Z_t = (1 - T)² Z_throttle`` and ``Z_e = S_peak/S``,
and ::

    MAP' = (p_ram Z_e/(Z_e + Z_airbox + Z_t) - MAP) / man-press-lag

with ``p_ram = p + f_ram (p_t - p)`` (``p`` ambient, ``p_t`` total pressure). JSBSim takes
one explicit Euler step of this per frame (and sets ``MAP`` to its target at once where the
lag is below the time step); here it is the ODE itself.

**Power** (``doAirFlow``, ``doFuelFlow``, ``doEnginePower``), SI as JSBSim::

    ve    = (γ - 1)/γ + (CR - min(p/MAP, CR))/(γ (CR - 1)),  γ = 1.3
    ṁ_air = V_d (N/60)/2 η_v ve MAP/(R T),  φ = 1.3 mixture 101325/p,  ṁ_fuel = ṁ_air φ/14.7
    IHP   = 3600 · 2.2046 ṁ_fuel / bsfc · ME(φ/14.7) - static-friction
    HP    = IHP + ((MAP - p) η_v - FMEP_dyn S 0.3048 - FMEP_static) V_d N/(cycles · 22371)

(``ME``: the file's ``MIXTURE`` table or JSBSim's default; ``bsfc`` the file's or JSBSim's
default from ``maxhp``, ``maxmp`` …). The engine is running with both magnetos (JSBSim
after ``propulsion/set-running``): no start, no spark fail, no stop below 80 % of the idle
RPM or at an indicated power under 1/8 hp (JSBSim would stop the engine there; here it
keeps running), no starvation, no fuel burn. Temperatures (cylinder head, exhaust gas,
oil) and oil pressure are JSBSim states that no thrust or power term reads: they are not
modelled, and a file that reads them is refused as reading an unknown property.
Superchargers (``numboostspeeds`` …) and engine functions are refused.

**Propeller** (``FGPropeller::Calculate``): with ``V`` the air velocity at the
propeller along its axis (``mTᵀ (v_air + ω_air × r)``), ``n = RPM_p/60``, ``D`` the
diameter, ``J = V/(D n)`` (``V/D`` for ``n <= 0.01``), the helical tip Mach
``M_h = √((π D n)² + V²)/a`` and the blade angle β::

    thrust = C_T(J, β) k_T C_T,M(M_h) ρ n² D⁴
    P_req  = C_P(J, β) k_P C_P,M(M_h) ρ max(n, 0.01)³ D⁵
    RPM_p' = 60/(2π) (550 HP - P_req) / (I_xx ω),   ω = 2π n  (÷ 1 instead of ω for ω <= 0.01)

(JSBSim steps ``RPM_p`` by one Euler step per frame and clips it at 0.) A fixed-pitch
propeller (``minpitch`` = ``maxpitch``) has tables of ``J`` alone; a variable-pitch one
tables of ``J`` (rows) and β (columns; one column: β unused, as ``FGTable``), β clamped to
``minpitch`` … ``maxpitch``. β is, by ``FGPropeller``'s mode:

- manual pitch (``constspeed`` 0): the FCS's ``propulsion/engine[i]/blade-angle`` where it
  sets one, else ``minpitch`` (JSBSim's start value, which nothing else changes);
- constant speed (``maxrpm`` given, or ``constspeed`` non-zero): the governor's state,
  ``FGPropeller::GetPowerRequired``'s per-frame ``β -= (RPM_req - RPM_p) dt`` as the ODE ::

      β' = RPM_p - RPM_req,   RPM_req = minrpm + (maxrpm - minrpm) A

  (deg/s; ``A`` the lever ``fcs/advance-pos-norm[i]``, from the input
  ``fcs/advance-cmd-norm[i]``, default 0 as JSBSim's), 0 for ``RPM_p`` at or below 200
  ("the oil pump does not work") and where it would drive β out of ``minpitch`` …
  ``maxpitch``. JSBSim steps β first in a frame and computes thrust and power with the
  new β; a continuous state has no such order. Feathering (``fcs/feather-cmd-norm``:
  JSBSim's ``β += (maxpitch - β)/300`` per frame) has no input here, and an FCS that sets
  ``fcs/feather-pos-norm[i]`` is refused; reversing (``reversepitch``) acts only on a
  turboprop's propeller in JSBSim, never on a piston engine's.

The force is the thrust along the thruster's axis at its ``<location>``, moved by the
P-factor (``p_factor`` in inches per radian of the local flow angle); the moment about the
c.g. adds the engine torque reaction ``-sense 550 HP/max(ω, 0.01)`` about the axis and
JSBSim's gyroscopic term ``ω_ib × (I_xx ω sense s_v) axis`` (``s_v`` = -1 for a
``version`` above 1).
"""

from __future__ import annotations

from pathlib import Path
from typing import ClassVar

import equinox as eqx
import jax
import jax.numpy as jnp

from ._fcs import STATE_KEY
from ._functions import Property, Table
from ._propeller import Propeller, _internal_table, _value, parse_propeller
from ._xml import Node, fail

PSF_PA = 47.88  # JSBSim's psftopa
INHG_PA = 3386.38  # JSBSim's inhgtopa
HP_FTLBS = 550.0  # JSBSim's hptoftlbssec
IN3_M3 = (1.0 / 12.0) ** 3 * 0.3048**3  # JSBSim's in3tom3
R_AIR = 287.3  # FGPiston's gas constant, J/(kg K)
STANDARD_PRESSURE = 101320.73  # FGPiston's standard_pressure, Pa
#: ``FGPiston``'s numbers: element -> (field, unit, default).
_NUMBERS = {
    "minmp": ("min_mp_inhg", "INHG", 6.5),
    "maxmp": ("max_mp_inhg", "INHG", 28.5),
    "man-press-lag": ("map_lag", "", 1.0),
    "displacement": ("displacement_in3", "IN3", 360.0),
    "maxhp": ("max_hp", "HP", 200.0),
    "static-friction": ("static_friction_hp", "HP", 1.5),
    "cycles": ("cycles", "", 4.0),
    "idlerpm": ("idle_rpm", "", 600.0),
    "maxrpm": ("max_rpm", "", 2800.0),
    "bsfc": ("bsfc", "LBS/HP*HR", -1.0),
    "volumetric-efficiency": ("volumetric_efficiency", "", 0.85),
    "compression-ratio": ("compression_ratio", "", 8.5),
    "bore": ("bore_in", "IN", 5.125),
    "stroke": ("stroke_in", "IN", 4.375),
    "air-intake-impedance-factor": ("z_airbox", "", -999.0),
    "ram-air-factor": ("ram_air_factor", "", 1.0),
    "dynamic-fmep": ("fmep_dynamic", "PA", 18400.0),
    "static-fmep": ("fmep_static", "PA", 46500.0),
    "peak-piston-speed": ("peak_piston_speed", "", 100.0),
}
#: Elements that only matter for the start, the temperatures or the trim's throttle range:
#: read by JSBSim, without effect on a running engine's power here.
_IGNORED = frozenset(
    {
        "sparkfaildrop",  # both magnetos on: no spark fail
        "maxthrottle",
        "minthrottle",
        "cylinders",
        "cylinder-head-mass",
        "cooling-factor",
        "starter-rpm",
        "starter-torque",
        "oil-pressure-relief-valve-psi",
        "design-oil-temp-degK",
        "oil-pressure-rpm-max",
        "oil-viscosity-index",
        "injected",  # not read by FGPiston
        "documentation",
        "description",
    }
)
_BOOST = ("numboostspeeds", "boostoverride", "boostmanual", "takeoffboost", "boost-loss-factor")
#: JSBSim's default ``Mixture_Efficiency_Correlation`` (fuel/air ratio -> efficiency).
_MIXTURE_X = (0.05, 0.05137, 0.05179, 0.0543, 0.05842, 0.06312, 0.06942, 0.07786, 0.08845,
              0.0927, 0.1012, 0.11455, 0.12158, 0.12435, 0.125)  # fmt: skip
_MIXTURE_Y = (0.0, 0.00862, 0.21552, 0.48276, 0.7069, 0.83621, 0.93103, 1.0, 1.0, 0.98276,
              0.93103, 0.72414, 0.4569, 0.23276, 0.0)  # fmt: skip
#: The properties a piston engine publishes (JSBSim's names under ``propulsion/engine[i]/``).
PUBLISHED = (
    "thrust-lbs",
    "engine-rpm",
    "propeller-rpm",
    "power-hp",
    "map-pa",
    "map-inhg",
    "prop-induced-velocity_fps",
    "advance-ratio",
    "helical-tip-Mach",
    "thrust-coefficient",
    "propeller-power-ftlbps",
    "propeller-torque-ftlb",
    "blade-angle",
)
#: Of them, those that are the state itself (the blade angle: the governor's state, or a
#: constant, ``minpitch``; an FCS that sets it defines it instead).
_FROM_STATE = ("engine-rpm", "propeller-rpm", "map-pa", "map-inhg", "blade-angle")
#: The flight-state properties the engine reads (``FGPropulsion``'s inputs).
AIR_READS = (
    "atmosphere/P-psf",
    "atmosphere/T-R",
    "atmosphere/rho-slugs_ft3",
    "atmosphere/a-fps",
    "propulsion/pt-lbs_sqft",
    "velocities/u-aero-fps",
    "velocities/v-aero-fps",
    "velocities/w-aero-fps",
    "velocities/p-aero-rad_sec",
    "velocities/q-aero-rad_sec",
    "velocities/r-aero-rad_sec",
    "velocities/pi-rad_sec",
    "velocities/qi-rad_sec",
    "velocities/ri-rad_sec",
)
_HALVINGS = 48  # bisection steps of the rest RPM: 3 maxrpm / 2**48 ≈ 3e-11 RPM


def _indexed(base: str, i: int) -> str:
    return base if i == 0 else f"{base}[{i}]"


class PropellerEngine(eqx.Module):
    """What a piston (`Piston`) and a turboprop (`jaxaero.jsbsim._turboprop.TurboProp`)
    engine share: the names of engine ``index``'s properties, its propeller's blade angle
    (the governor's state ``x[2]``, the FCS's ``blade-angle`` where ``pitch_set``, else
    ``minpitch``), the evaluation of ``quantities`` once per environment, its force and
    moment, and what it reads. A subclass has the fields ``index``, ``where``,
    ``propeller``, ``pitch_set`` and gives ``quantities``, ``derivative``, ``rest_state``,
    ``_input_names`` and its `PUBLISHED` values."""

    #: The engine's values, JSBSim's ``<prefix>/<name>`` properties.
    PUBLISHED: ClassVar[tuple] = ()

    @property
    def prefix(self) -> str:
        return _indexed("propulsion/engine", self.index)

    @property
    def key(self) -> str:
        return STATE_KEY + self.prefix

    @property
    def throttle(self) -> str:
        return _indexed("fcs/throttle-pos-norm", self.index)

    @property
    def advance(self) -> str:
        """The governor's lever, ``fcs/advance-pos-norm[i]`` (0: ``minrpm``, 1: ``maxrpm``)."""
        return _indexed("fcs/advance-pos-norm", self.index)

    @property
    def governed(self) -> bool:
        return self.propeller.mode == "governed"

    def function(self, name: str) -> str:
        return f"{self.prefix}/{name}"

    @property
    def published(self) -> tuple:
        return tuple(n for n in self.PUBLISHED if not (self.pitch_set and n == "blade-angle"))

    def inputs(self, env) -> dict:
        """What the engine reads, from the environment."""
        return {n: env.get(n) for n in self._input_names()}

    def pitch(self, x, inp):
        """The blade angle (deg): the governor's state, the FCS's ``blade-angle``, or
        ``minpitch``."""
        if self.governed:
            return x[2]
        if self.pitch_set:
            return inp[self.function("blade-angle")]
        return self.propeller.min_pitch

    def state(self, env):
        x = env.values.get(self.key)
        return self.rest_state(env) if x is None else x

    def evaluate(self, env) -> dict:
        """`quantities` at the environment's state (or at rest), each value also stored in
        the environment under its property (``<prefix>/<name>``)."""
        cached = env.values.get(self.function(".quantities"))
        if cached is not None:
            return cached
        out = self.quantities(self.state(env), self.inputs(env))
        env.values[self.function(".quantities")] = out
        for k in self.PUBLISHED:
            env.values.setdefault(self.function(k), out[k])
        return out

    def force_moment(self, env):
        """Body-axis force (lbf) and moment about the c.g. (lbf ft) of the propeller."""
        out = self.evaluate(env)
        return out["force_b"], out["moment_b"]

    def __call__(self, env):
        return self.evaluate(env)["thrust-lbs"]

    def _read(self, name: str) -> Property:
        return Property(name, 1.0, self.where)

    def output_reads(self):
        """What the published values read with the state given."""
        for n in self._input_names(rates=False):
            yield self._read(n)

    def rest_reads(self):
        return self.rate_reads()

    def reads(self):
        return self.rate_reads()

    def rate_reads(self):
        for n in self._input_names():
            yield self._read(n)


class Piston(PropellerEngine):
    """One ``piston_engine`` with its propeller, running (see the module docstring).

    State: ``(RPM_p, MAP)`` (propeller RPM, manifold pressure in Pa), with a
    constant-speed propeller ``(RPM_p, MAP, β)`` (β the governor's blade angle, deg), in
    ``state.engine["engines"][prefix]``. Its values are JSBSim's properties ``<prefix>/``
    ``thrust-lbs``, ``engine-rpm``, ``propeller-rpm``, ``power-hp``, ``map-inhg``,
    ``prop-induced-velocity_fps``, ``blade-angle`` … (`PUBLISHED`), which any function may
    read. ``pitch_set``: the FCS sets ``<prefix>/blade-angle`` (a manual variable-pitch
    propeller's angle; else it is ``minpitch``).
    """

    index: int = eqx.field(static=True)
    name: str = eqx.field(static=True)
    where: str = eqx.field(static=True)
    propeller: Propeller
    min_mp_inhg: jnp.ndarray
    max_mp_inhg: jnp.ndarray
    map_lag: jnp.ndarray
    displacement_in3: jnp.ndarray
    max_hp: jnp.ndarray
    static_friction_hp: jnp.ndarray
    cycles: jnp.ndarray
    idle_rpm: jnp.ndarray
    max_rpm: jnp.ndarray
    bsfc: jnp.ndarray
    volumetric_efficiency: jnp.ndarray
    compression_ratio: jnp.ndarray
    bore_in: jnp.ndarray
    stroke_in: jnp.ndarray
    z_airbox: jnp.ndarray
    ram_air_factor: jnp.ndarray
    fmep_dynamic: jnp.ndarray
    fmep_static: jnp.ndarray
    peak_piston_speed: jnp.ndarray
    mixture: Table
    size: int = eqx.field(static=True, default=2)
    pitch_set: bool = eqx.field(static=True, default=False)
    PUBLISHED: ClassVar[tuple] = PUBLISHED

    # -- names --------------------------------------------------------------------------
    @property
    def mixture_position(self) -> str:
        return _indexed("fcs/mixture-pos-norm", self.index)

    @property
    def commands(self) -> tuple:
        """The commands besides throttle and mixture: ``(what, default)``, an input
        ``fcs/<what>-cmd-norm[i]`` that sets ``fcs/<what>-pos-norm[i]`` unless the FCS
        does (``FGFCS::Run``): the propeller lever of a constant-speed propeller, default
        0 (JSBSim's)."""
        return (("advance", 0.0),) if self.governed else ()

    @property
    def state_names(self) -> tuple:
        """JSBSim's properties (short names) of the state, in order."""
        return ("propeller-rpm", "map-pa", "blade-angle")[: self.size]

    def state_from_properties(self, given: dict):
        """The state from JSBSim's ``propeller-rpm``, ``map-pa`` (and a constant-speed
        propeller's ``blade-angle``) in ``given``."""
        return jnp.stack([given[self.function(n)] for n in self.state_names])

    # -- derived numbers (FGPiston's constructor) ---------------------------------------
    def _derived(self):
        """``(ISFC, Z_airbox, Z_throttle)`` as ``FGPiston`` derives them."""
        rated_speed = self.max_rpm * self.stroke_in / 360.0
        disp_si = self.displacement_in3 * IN3_M3
        pmep = (29.92 - self.max_mp_inhg) * INHG_PA * self.volumetric_efficiency
        fmep = self.fmep_dynamic * rated_speed * 0.3048 + self.fmep_static
        hp_loss = (pmep + fmep) * disp_si * self.max_rpm / (self.cycles * 22371.0)
        isfc_default = (
            1.1 * self.displacement_in3 * self.max_rpm * self.volumetric_efficiency
            * (self.max_mp_inhg / 29.92)
        ) / (9411.0 * (self.max_hp + hp_loss - self.static_friction_hp))  # fmt: skip
        isfc = jnp.where(self.bsfc < 0, isfc_default, self.bsfc)
        max_map = jnp.minimum(self.max_mp_inhg, 29.9) * INHG_PA
        min_map = self.min_mp_inhg * INHG_PA
        ze = self.peak_piston_speed / rated_speed
        z_airbox = jnp.where(
            self.z_airbox < 0, STANDARD_PRESSURE * ze / max_map - ze, self.z_airbox
        )
        idle_speed = self.idle_rpm * self.stroke_in / 360.0
        z_throttle = (self.peak_piston_speed / idle_speed) * (
            STANDARD_PRESSURE / min_map - 1.0
        ) - z_airbox
        return isfc, z_airbox, z_throttle

    # -- equations ----------------------------------------------------------------------
    def _input_names(self, rates: bool = True) -> tuple:
        names = (*AIR_READS, self.throttle, self.mixture_position)
        if self.pitch_set:
            names += (self.function("blade-angle"),)
        if self.governed and rates:
            names += (self.advance,)
        return names

    def _map_target(self, rpm_p, inp):
        """``p_ram Z_e/(Z_e + Z_airbox + Z_t)`` (Pa) at propeller RPM ``rpm_p``."""
        _, z_airbox, z_throttle = self._derived()
        p_amb = inp["atmosphere/P-psf"] * PSF_PA
        p_total = inp["propulsion/pt-lbs_sqft"] * PSF_PA
        p_ram = (p_total - p_amb) * self.ram_air_factor + p_amb
        speed = rpm_p * self.propeller.gear_ratio * self.stroke_in / 360.0
        zt = (1.0 - inp[self.throttle]) ** 2 * z_throttle
        safe = jnp.where(speed > 0, speed, 1.0)
        ze = jnp.where(speed > 0, self.peak_piston_speed / safe, 999999.0)
        return p_ram * ze / (ze + z_airbox + zt)

    def _power_hp(self, rpm_p, manifold, inp):
        """``HP``: the engine's brake power (hp) at propeller RPM ``rpm_p`` and manifold
        pressure ``manifold`` (Pa)."""
        isfc, _, _ = self._derived()
        rpm = rpm_p * self.propeller.gear_ratio
        p_amb = inp["atmosphere/P-psf"] * PSF_PA
        t_amb = inp["atmosphere/T-R"] / 1.8
        speed = rpm * self.stroke_in / 360.0
        cr = self.compression_ratio
        ratio = jnp.minimum(jnp.where(manifold < 1.0, cr, p_amb / manifold), cr)
        gamma = 1.3
        ve = (gamma - 1.0) / gamma + (cr - ratio) / (gamma * (cr - 1.0))
        disp_si = self.displacement_in3 * IN3_M3
        v_dot_air = disp_si * (rpm / 60.0) / 2.0 * self.volumetric_efficiency * ve
        m_dot_air = v_dot_air * manifold / (R_AIR * t_amb)
        equivalence = 1.3 * inp[self.mixture_position] * 101325.0 / p_amb
        m_dot_fuel = m_dot_air * equivalence / 14.7
        fuel_pph = m_dot_fuel * 2.2046 * 3600.0
        efficiency = self.mixture.lookup([equivalence / 14.7])
        fmep = -self.fmep_dynamic * speed * 0.3048 - self.fmep_static
        indicated = fuel_pph / isfc * efficiency - self.static_friction_hp
        pmep = (manifold - p_amb) * self.volumetric_efficiency
        pumping = (pmep + fmep) * disp_si * rpm / (self.cycles * 22371.0)
        return indicated + pumping

    def quantities(self, x, inp) -> dict:
        """Every published value (`PUBLISHED`, short names), the body-axis force (lbf) and
        moment about the c.g. (lbf ft), and the state's rates, at state ``x``."""
        p = self.propeller
        rpm_p, manifold = x[0], x[1]
        hp = self._power_hp(rpm_p, manifold, inp)
        power = HP_FTLBS * hp
        power = jnp.where(rpm_p * p.gear_ratio <= 0.1, jnp.maximum(power, 0.0), power)
        pitch = self.pitch(x, inp)
        out = p.calculate(rpm_p, power, inp, pitch)
        map_rate = (self._map_target(rpm_p, inp) - manifold) / self.map_lag
        rates = [out.pop("rpm_rate"), map_rate]
        if self.governed:
            rates.append(p.pitch_rate(rpm_p, pitch, inp[self.advance]))
        out.update({
            "engine-rpm": rpm_p * p.gear_ratio,
            "propeller-rpm": rpm_p,
            "power-hp": hp,
            "map-pa": manifold,
            "map-inhg": manifold / INHG_PA,
            "rates": jnp.stack(rates),
        })  # fmt: skip
        return out

    def derivative(self, x, env):
        """``(RPM_p', MAP')`` (RPM/s, Pa/s; and ``β'``, deg/s, with a governor) at state
        ``x``."""
        return self.quantities(x, self.inputs(env))["rates"]

    def _excess_power(self, rpm_p, inp, pitch):
        """Engine minus propeller power (ft lbf/s) at propeller RPM ``rpm_p`` and blade
        angle ``pitch``, the manifold pressure at its target: what `rest_state` zeroes."""
        manifold = self._map_target(rpm_p, inp)
        power = HP_FTLBS * self._power_hp(rpm_p, manifold, inp)
        return power - self.propeller.power_required(rpm_p, inp, pitch)

    def rest_state(self, env):
        """The running engine at rest for the present throttle (and propeller lever) and
        flight state: the RPM where engine and propeller power balance (bisection over
        1 … 3 ``maxrpm`` propeller RPM, converging on the upper, stable root), the manifold
        pressure at its target for that RPM. With a governor, first the blade angle that
        balances them at the governed RPM ``RPM_req`` (bisection over ``minpitch`` …
        ``maxpitch``; the end of the range where none does: the RPM then settles above or
        below ``RPM_req`` with the angle held, where the governor's rate vanishes too).
        Each root by `_root` (its derivative by the implicit function theorem). Computed
        once per environment."""
        cached = env.values.get(self.key + " at rest")
        if cached is not None:
            return cached
        inp = self.inputs(env)
        p = self.propeller
        like = jnp.zeros_like(jax.lax.stop_gradient(inp[self.throttle]))
        if not self.governed:
            pitch = self.pitch(None, inp)
        else:
            target = p.min_rpm + (p.max_rpm - p.min_rpm) * inp[self.advance]

            def excess_at_target(beta):
                return self._excess_power(target, inp, beta)

            root = _root(excess_at_target, like + p.min_pitch, like + p.max_pitch)
            low, high = excess_at_target(p.min_pitch), excess_at_target(p.max_pitch)
            end = jnp.where(high >= 0, p.max_pitch, p.min_pitch)
            pitch = jnp.where((low > 0) & (high < 0), root, end)
        high = jax.lax.stop_gradient(3.0 * self.max_rpm / p.gear_ratio)
        rpm_p = _root(lambda rpm: self._excess_power(rpm, inp, pitch), like + 1.0, like + high)
        out = [rpm_p, self._map_target(rpm_p, inp)] + ([pitch] if self.governed else [])
        out = jnp.stack(out)
        env.values[self.key + " at rest"] = out
        return out

    # -- the property graph: the engine is the definition of its thrust-lbs ------------
    def definitions(self, functions: dict) -> dict:
        out = {self.function(k): PistonValue(self.prefix, k, self.where) for k in PUBLISHED}
        out[self.function("thrust-lbs")] = self
        out.update(functions)
        return out


def _root(f, low, high):
    """The root of ``f`` in ``low`` … ``high`` where ``f`` falls through 0 (``high`` where
    ``f`` is positive throughout, ``low`` where negative): `_HALVINGS` bisection steps,
    its derivative by the implicit function theorem (``jax.lax.custom_root``; exact only
    at a true root)."""
    low, high = jax.lax.stop_gradient(low), jax.lax.stop_gradient(high)

    def solve(g, guess):
        def halve(_, bounds):
            lo, hi = bounds
            mid = 0.5 * (lo + hi)
            up = g(mid) > 0
            return jnp.where(up, mid, lo), jnp.where(up, hi, mid)

        lo, hi = jax.lax.fori_loop(0, _HALVINGS, halve, (guess * 0 + low, guess * 0 + high))
        return 0.5 * (lo + hi)

    def tangent_solve(g, y):
        slope = g(jnp.ones_like(y))  # 0 only off a root (a blade angle held at an end)
        return y / jnp.where(slope == 0, 1.0, slope)

    return jax.lax.custom_root(f, jnp.zeros_like(low), solve, tangent_solve)


class PistonValue(eqx.Module):
    """A published value ``name`` of the piston or turboprop engine ``prefix`` (the engine,
    the definition of ``<prefix>/thrust-lbs``, computes it); ``from_state``: the names that
    are the engine's state (read nothing with the state given)."""

    prefix: str = eqx.field(static=True)
    name: str = eqx.field(static=True)
    where: str = eqx.field(static=True)
    from_state: tuple = eqx.field(static=True, default=_FROM_STATE)

    def __call__(self, env):
        return env.definitions[f"{self.prefix}/thrust-lbs"].evaluate(env)[self.name]

    def _engine_reads(self):
        yield Property(f"{self.prefix}/thrust-lbs", 1.0, self.where)

    def output_reads(self):
        return iter(()) if self.name in self.from_state else self._engine_reads()

    def rest_reads(self):
        return self._engine_reads()

    def reads(self):
        return self._engine_reads()


def parse_piston(node: Node, index: int, engine: Node, propeller: Propeller,
                 fcs: frozenset = frozenset()) -> tuple:  # fmt: skip
    """A ``<piston_engine>`` element -> (`Piston`, its functions by property: none);
    ``fcs``: the properties the FCS defines."""
    values: dict = {}
    mixture = None
    for child in node.children:
        tag = child.tag
        if tag in _NUMBERS:
            field, unit, _ = _NUMBERS[tag]
            values[field] = _value(child, unit)
        elif tag in _BOOST or tag.startswith(("ratedboost", "ratedpower", "ratedrpm", "ratedalt")):
            raise fail(child, "superchargers (<numboostspeeds> …) are not supported yet.")
        elif tag == "table":
            name = child.attrib.get("name", "")
            if name == "MIXTURE":
                mixture = _internal_table(child)
            elif name != "COMBUSTION":  # COMBUSTION: the exhaust gas temperature only
                raise fail(child, f"a piston engine table {name!r} is not one JSBSim knows.")
        elif tag == "function":
            raise fail(child, "a piston engine's <function> is not supported yet.")
        elif tag not in _IGNORED:
            raise fail(child, f"<{tag}> in a <piston_engine> is not supported yet.")
    numbers_ = {f: jnp.asarray(float(values.get(f, d))) for f, _, d in _NUMBERS.values()}
    if not float(numbers_["map_lag"]) > 0:
        raise fail(node.find("man-press-lag"), "<man-press-lag> must be positive (s).")
    if mixture is None:
        mixture = Table((), jnp.asarray(_MIXTURE_X), None, jnp.asarray(_MIXTURE_Y))
    prefix = _indexed("propulsion/engine", index)
    feather = _indexed("fcs/feather-pos-norm", index)
    pitch_set = f"{prefix}/blade-angle" in fcs
    if propeller.mode != "fixed" and feather in fcs:
        raise fail(
            engine,
            f"the FCS sets {feather!r}: feathering is not supported yet by jaxaero.jsbsim "
            "(JSBSim's feathering step is per frame).",
        )
    if pitch_set and propeller.mode != "manual":
        raise fail(
            engine,
            f"the FCS sets '{prefix}/blade-angle' of a {propeller.mode}-pitch propeller: "
            "jaxaero.jsbsim supports it only on a manual variable-pitch one (constspeed 0).",
        )
    piston = Piston(
        index=index,
        name=node.attrib.get("name", ""),
        where=engine.where,
        propeller=propeller,
        mixture=mixture,
        size=3 if propeller.mode == "governed" else 2,
        pitch_set=pitch_set,
        **numbers_,
    )
    return piston, {}


def piston_engine(document: Node, i: int, engine: Node, thruster: Node, folder: Path, root,
                  cg_in, find, fcs=frozenset()):  # fmt: skip
    """The engine ``i`` of ``<engine>`` with its propeller (``find``: `_document`; ``fcs``:
    the properties the FCS defines)."""
    prop = find(thruster, folder, root, "thruster", {"propeller", "direct", "nozzle", "rotor"})
    if prop.tag != "propeller":
        raise fail(prop, f"a piston engine with a <{prop.tag}> thruster is not supported yet.")
    propeller = parse_propeller(prop, thruster, cg_in)
    return parse_piston(document, i, engine, propeller, frozenset(fcs))
