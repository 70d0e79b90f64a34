"""The flight model of a JSBSim aircraft: its aerodynamics, FCS and mass balance on
jaxaero's sequential 6-DoF equations.

Per evaluation, as JSBSim orders it: the flight state gives JSBSim's air-data properties
(`state_properties`, in JSBSim's units), the pilot commands and the FCS components give
the ``fcs/`` properties, the aerodynamic functions give forces along their axes and
moments about the aerodynamic reference point, which are transferred to the c.g. as
``FGAerodynamics`` does; the equations of motion are those of
``jaxaero.SixDofSequential`` (DESIGN.md §5).
"""

from __future__ import annotations

import dataclasses
import math
from typing import ClassVar

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from .._frames import (
    dcm_b_abar,
    dcm_from_quat_normalized,
    euler_from_quat,
    matmul3_nt,
    matvec3,
    quat_mul,
    quat_y,
    quat_z,
    rmatvec3,
)
from ..aircraft import Aircraft
from ..atmosphere import G0, AbstractAtmosphere
from ..earth import AbstractEarth
from ..models import SixDofState
from ..models._base import (
    ATTITUDE_KEYWORDS,
    POSITION_VELOCITY_KEYWORDS,
    AbstractModel,
    InitialCondition,
    Outputs,
    check_airspeed,
    check_unit_quaternion,
    model_outputs,
    translational,
)
from ..models._six_dof import angle_rates, rotational_acceleration, sequential_derivative
from ..wind import Calm
from ..wind._kinematics import aerodynamic_rates
from ._aerodynamics import (
    G_FT,
    air_data_properties,
)
from ._auxiliary import (
    FPS_TO_KTS,
    PILOT_PROPERTIES,
    STD_SL_DENSITY,
    calibrated_airspeed_fps,
    pilot_load_factors,
    pitot_total_pressure,
)
from ._external import ExternalReactions
from ._fcs import DynamicComponent
from ._functions import (
    Environment,
    normalise,
)
from ._initial import initial_keywords
from ._piston import Piston
from ._propulsion import Turbine, density_altitude_ft, indexed
from ._turboprop import TurboProp

FT = 0.3048  # m
SLUG = 14.593902937206364  # kg (= lbf s²/ft)
LBF = 4.4482216152605  # N

#: Pilot commands (FGFCS's properties) and their defaults: the model's inputs.
PILOT_COMMANDS = {
    "fcs/aileron-cmd-norm": 0.0,
    "fcs/elevator-cmd-norm": 0.0,
    "fcs/rudder-cmd-norm": 0.0,
    "fcs/flap-cmd-norm": 0.0,
    "fcs/speedbrake-cmd-norm": 0.0,
    "fcs/spoiler-cmd-norm": 0.0,
    "fcs/pitch-trim-cmd-norm": 0.0,
    "fcs/roll-trim-cmd-norm": 0.0,
    "fcs/yaw-trim-cmd-norm": 0.0,
    "fcs/throttle-cmd-norm": 0.0,
    "fcs/mixture-cmd-norm": 1.0,
    "fcs/steer-cmd-norm": 0.0,
    "gear/gear-cmd-norm": 1.0,
}
#: FGFCS's surface positions: ``fcs/<s>-pos-rad`` and ``-deg`` are one value, ``mag-``
#: its magnitude (``FGFCS::SetDePos``); ``-norm`` is separate.
SURFACES = ("elevator", "left-aileron", "right-aileron", "rudder", "flap", "speedbrake", "spoiler")
#: ``FGAtmosphere``'s Sutherland law: ``μ = β T^1.5/(S + T)`` (slug/(ft s), T in °R).
SUTHERLAND_BETA, SUTHERLAND_T = 2.269690e-08, 198.72
#: Flight-state properties `state_properties` supplies (JSBSim's names and units).
STATE_PROPERTIES = (
    "aero/alpha-rad",
    "aero/beta-rad",
    "aero/alpha-deg",
    "aero/beta-deg",
    "aero/mag-beta-rad",
    "aero/qbar-psf",
    "aero/qbar-area",
    "aero/bi2vel",
    "aero/ci2vel",
    "aero/h_b-mac-ft",
    "aero/h_b-cg-ft",
    "aero/Re",
    "velocities/vt-fps",
    "velocities/mach",
    "velocities/vc-fps",
    "velocities/vc-kts",
    "velocities/ve-fps",
    "velocities/ve-kts",
    "velocities/vg-fps",
    "velocities/u-fps",
    "velocities/v-fps",
    "velocities/w-fps",
    "velocities/u-aero-fps",
    "velocities/v-aero-fps",
    "velocities/w-aero-fps",
    "velocities/p-aero-rad_sec",
    "velocities/q-aero-rad_sec",
    "velocities/r-aero-rad_sec",
    "velocities/p-rad_sec",
    "velocities/q-rad_sec",
    "velocities/r-rad_sec",
    "atmosphere/rho-slugs_ft3",
    "atmosphere/sigma",
    "atmosphere/density-altitude",
    "atmosphere/P-psf",
    "atmosphere/T-R",
    "atmosphere/a-fps",
    "propulsion/pt-lbs_sqft",
    "velocities/pi-rad_sec",
    "velocities/qi-rad_sec",
    "velocities/ri-rad_sec",
    "position/h-sl-ft",
    "position/h-agl-ft",
    "attitude/phi-rad",
    "attitude/theta-rad",
    "attitude/psi-rad",
    "attitude/roll-rad",
    "attitude/pitch-rad",
    "attitude/heading-true-rad",
)
#: The rates of α and β (``load``'s ``alphadot``): property -> (which, scale from rad/s).
RATE_PROPERTIES = {
    "aero/alphadot-rad_sec": ("alpha", 1.0),
    "aero/alphadot-deg_sec": ("alpha", 180.0 / math.pi),
    "aero/betadot-rad_sec": ("beta", 1.0),
    "aero/betadot-deg_sec": ("beta", 180.0 / math.pi),
}


class JSBSimInputs(eqx.Module):
    """What a `JSBSimModel` applied: ``commands`` (every input property, defaults filled in),
    ``fcs`` (the value of every property its FCS components define, e.g.
    ``fcs/elevator-pos-rad``) and ``aero`` (the aerodynamic-state properties the model
    computed for the functions: ``aero/cl-squared`` and, unless ``alphadot='refuse'``,
    ``aero/alphadot-rad_sec``, ``aero/betadot-rad_sec``) and ``propulsion`` (each turbine's
    ``propulsion/engine[i]/n1``, ``n2`` (%) and ``thrust-lbs`` (lbf); each piston engine's
    ``thrust-lbs``, ``engine-rpm``, ``propeller-rpm``, ``power-hp``, ``map-inhg`` … (the
    names of ``jaxaero.jsbsim._piston.PUBLISHED``); engine 0 without ``[0]``), JSBSim's
    units; ``aero`` also holds the pilot's ``accelerations/n-pilot-[xyz]-norm`` where the
    file reads them. ``throttle``: ``fcs/throttle-cmd-norm`` (engine 0's)."""

    commands: dict
    fcs: dict
    aero: dict = eqx.field(default_factory=dict)
    propulsion: dict = eqx.field(default_factory=dict)

    @property
    def throttle(self):
        return self.commands.get("fcs/throttle-cmd-norm", jnp.zeros(()))


class JSBSimModel(AbstractModel):
    """A JSBSim aircraft flown on jaxaero's sequential 6-DoF equations (`load` builds it).

    **In flight only**: no ground reactions (contacts are not read). Propulsion: turbine
    engines with direct thrusters, piston engines with fixed-pitch, variable-pitch and
    constant-speed propellers (below);
    other engines are refused, or every engine is ignored with
    ``load(..., without_propulsion=True)``. State:
    ``jaxaero.SixDofState``. Inputs: a dict keyed by JSBSim property names
    (``input_names``: the pilot commands ``fcs/elevator-cmd-norm``, ``fcs/aileron-cmd-norm``
    …, the file's declared ``<property value=...>``, and surface positions that no
    component of the file drives, such as ``fcs/elevator-pos-rad`` of a file without FCS);
    a missing one takes its default (0; ``fcs/mixture-cmd-norm``, ``gear/gear-cmd-norm``,
    ``gear/gear-pos-norm`` 1). Give them as ``controls=ConstantInputs({...})``, a
    ``Schedule(times, {...})`` or any ``(t, state) -> dict``. The aerodynamic functions see
    JSBSim's properties computed from the state and the wind (`state_properties`): rates
    relative to the air mass, ``position/h-sl-ft`` the geodetic height (JSBSim measures it
    along the radius: about 0.1 ft higher at mid latitudes), and ``position/h-agl-ft`` the
    same (the terrain at sea level, as ``simulate``'s default ``ground_altitude``). The
    static FCS components are evaluated at each time from the inputs, where JSBSim uses the
    last frame's air data for the same (a difference of one time step).

    **Aerodynamic state.** ``aero/cl-squared`` is the square of the *current* lift
    coefficient ``L/(q̄ S_w)``: the lift axes are evaluated first (they must not read it),
    then the others (`Aerodynamics`); JSBSim's is the last frame's, one time step behind.
    ``aero/alphadot-rad_sec``, ``aero/betadot-rad_sec`` (and ``-deg_sec``) are, with
    ``alphadot='model'`` (see `load`), the α̇ and β̇ of these equations of motion
    (``jaxaero.models._six_dof.angle_rates``): the forces are evaluated, then the
    translational equations give α̇ and β̇, then the moments and FCS rates see them. Where
    no force reads them (``forces_read_rates``: in flight, at rest), this is exact: the α̇
    the moments see is the state derivative's. Otherwise ``x = (α̇, β̇)`` is the fixed point
    ``x = g(x)`` of "the forces at ``x`` → the translational equations → α̇, β̇": the forces
    are evaluated at ``x = 0`` with their derivative in ``x`` (one forward-mode pass), the
    2×2 system ``(I − G) x = g(0)``, ``G = ∂g/∂x``, gives ``x``, and the forces are
    evaluated again at ``x``; the state derivative, the moments, the FCS and
    ``JSBSimInputs.aero`` all see that one ``x``. This is exact (to round-off, 1e-15
    relative on the f22) where the forces are affine in α̇, β̇ (a coefficient times
    ``α̇ c̄/2V``, as a ``C_L_α̇`` term); otherwise it is one Newton step from ``x = 0``,
    and the state derivative's α̇ differs from the moments' by that step's residual,
    second order in α̇. (One fixed-point iteration instead, forces at the first pass's α̇,
    left the moments ``k α̇`` off, ``k = −q̄ S_w (∂C_L/∂α̇)/(m V cos β)``: 1.3 % on the
    f22.) JSBSim uses the last frame's α̇ and β̇, from its body-axis accelerations
    (``FGAuxiliary``; the same as here in calm air), O(dt) behind.
    ``JSBSimInputs.aero`` holds the values used.

    **FCS states.** Components with a state (filters, integrators, PIDs, actuators with a
    lag, rate limit or hysteresis, kinematic transitions: `DynamicComponent`, equations in
    ``jaxaero.jsbsim._fcs``) are integrated in continuous time with the flight. Their
    states are in the state's extra slot: ``state.engine == {"fcs": {property: x}}``, one
    1-D array per component (keyed by the property its name defines, e.g.
    ``"fcs/elevator-actuator"``; a second-order filter has 2 numbers, an actuator one per
    lag, rate limit and hysteresis, the others 1); ``engine`` is None for an aircraft
    without them and without engines. ``dynamic`` lists
    the components. ``initial_state`` and ``initial_state_from_jsbsim`` put them at rest
    for the default inputs (calm air, t = 0); `fcs_at_rest` for any inputs, wind and time
    (integrals kept). JSBSim instead starts filters, integrals and kinematic transitions at
    0 and actuators at their first input, which is the same where zero commands and the
    flight state leave them at 0, but not, e.g., for the f22's half-throttle lags and its
    flaps scheduled on the calibrated airspeed (30° at rest at 189 kt; JSBSim's start from
    0): to fly from JSBSim's start without a trim, set the states from its component
    values (`fcs_from_values`, as ``tests/jsbsim_flight_case.start_state`` does). The
    outputs of every component are properties other components and the aerodynamics
    read, and are reported in ``JSBSimInputs.fcs``. Trim (``jaxaero.trim``) solves with
    the FCS at rest for the trial inputs, and its ``result.state`` has the FCS at rest for
    the trimmed inputs (`trim_state`). Where a
    loop of properties runs through filters (``rest_loop`` names it), there is no
    one-pass rest: the states start at 0 and `fcs_at_rest` and trim are refused. The f16's
    g-loop is such a loop (the pilot's load factor, a pid with a proportional path, the
    elevator's kinematic, the forces); its states are then set from JSBSim's own component
    values after JSBSim's trim (`fcs_from_values`, ``fcs_value_properties``: a kinematic at
    its value, a pid's integral its value less ``kp`` times its input) rather than solved
    here: a rest of those states for given commands and flight state need not exist (the
    pids' integrals rest only where their input is 0, which the flight state, not the FCS,
    decides), and JSBSim's trim is the start JSBSim itself flies from. A kinematic follows
    its input from its own state; JSBSim's ``FGKinemat`` instead restarts each frame from
    the present value of its first ``<output>`` property, which matters only where another
    component writes that property too (the f16's ``fcs/yaw-load-pid`` writes
    ``fcs/rudder-pos-norm``, the rudder kinematic's output: JSBSim's rudder then follows
    the pid plus one frame's traverse step, a dt-dependent value; not modelled here, see
    ``benchmarks/README.md``, jsbsim_flights).

    **Auxiliary properties** (``FGAuxiliary``, ``FGPropagate``). ``velocities/vc-kts``,
    ``vc-fps``: the calibrated airspeed from the compressible pitot formula
    (``jaxaero.jsbsim._auxiliary.calibrated_airspeed_fps``: the impact pressure of the
    Mach and static pressure, isentropic or Rayleigh's above Mach 1, read back at the
    standard sea level); ``velocities/vg-fps``: the horizontal speed over the ground;
    ``velocities/u-fps``, ``v-fps``, ``w-fps``: the Earth-relative velocity in body axes
    (JSBSim's ``FGPropagate`` UVW; ``u-aero-fps`` … are the air-relative ones).
    ``accelerations/n-pilot-x-norm``, ``-y-``, ``-z-``: the specific force at the
    ``EYEPOINT`` (``<metrics>``; default the structural origin) over standard gravity,
    ``(F/m + ω̇ × r + ω × (ω × r))/g₀`` in body axes with the inertial body rate ω (about
    −1 for ``n_z`` in level flight). These are this evaluation's: the forces and moments
    are evaluated first, then the load factors, then the FCS values and rates that read
    them (JSBSim uses last frame's accelerations); forces or moments that read them with
    no FCS state between (an algebraic loop) are refused at `load`. ``JSBSimInputs.aero``
    reports them.

    **Stall hysteresis.** ``aero/stall-hyst-norm`` (JSBSim's ``FGAerodynamics`` latch: 1
    once α exceeds ``<hysteresis_limits>``' ``max``, 0 once it drops below ``min``,
    unchanged between) is an FCS state, ``state.engine["fcs"]["aero/stall-hyst-norm"]``,
    following the latch's target at the tracking gain (``x' = k (target - x)``, as an
    actuator's hysteresis), so that the tables that read it interpolate a continuous value.
    At rest (``initial_state``, `fcs_at_rest`, trim) it is the latch's value from 0,
    JSBSim's start: 1 above ``max``, else 0. Where the file has no limits, or one of them is
    0 (JSBSim then never sets it), it is 0.

    **External reactions.** The ``<external_reactions>`` forces and moments
    (``jaxaero.jsbsim._external``, ``external``) add to the aerodynamic and propulsive
    ones at the magnitudes of their inputs; `external_properties` evaluates them at a
    state.

    **Propulsion.** Each ``<engine>`` with a ``turbine_engine`` and a ``direct`` thruster
    (`Turbine`, equations in ``jaxaero.jsbsim._propulsion``) is running from the start (as
    JSBSim after ``propulsion/set-running = -1``; no start, cut-off, stall or starvation)
    and adds its thrust along the thruster's orientation at the thruster's location (the
    moment about the c.g.). Its spools are continuous states,
    ``state.engine["engines"][prefix] = (N1, N2)`` (%), ``prefix`` ``propulsion/engine`` for
    engine 0, ``propulsion/engine[i]`` for the others (`engines` lists them), following
    JSBSim's targets at its spool rates (its per-frame ``Seek`` in continuous time, with the
    tracking gain of ``load``). Their inputs are ``fcs/throttle-cmd-norm[i]`` (engine 0:
    ``fcs/throttle-cmd-norm``; one command per engine, as JSBSim's), which set
    ``fcs/throttle-pos-norm[i]`` unless the FCS does; ``propulsion/engine[i]/n1``, ``n2``,
    ``thrust-lbs`` and the engine file's ``IdleThrust``, ``MilThrust`` … are properties the
    functions and components may read, and ``JSBSimInputs.propulsion`` reports them
    (``trajectory.inputs.propulsion["propulsion/engine/thrust-lbs"]``). The spools start
    at rest for the inputs (`state_from`, `fcs_at_rest`), as JSBSim's do on the first frame
    after ``run_ic``. Fuel is not burnt: the tanks keep their initial contents (JSBSim
    with ``propulsion/fuel_freeze``). `propulsion_properties` evaluates the engines at
    given JSBSim properties. Trim: the unknowns include ``fcs/throttle-cmd-norm``, applied
    to every engine (`trim_inputs`), and ``result.state`` has the spools at rest.

    **Piston engines.** Each ``<engine>`` with a ``piston_engine`` and a ``propeller``
    (`Piston`, equations in ``jaxaero.jsbsim._piston``) runs from the start
    with both magnetos on (no start, stop or starvation). Its state is
    ``state.engine["engines"][prefix] = (RPM_p, MAP)``, with a constant-speed propeller
    ``(RPM_p, MAP, β)`` (β the governor's blade angle, deg, JSBSim's
    ``propulsion/engine[i]/blade-angle``, driven toward the RPM that the lever
    ``fcs/advance-cmd-norm[i]``, an input, sets: ``FGPropeller``'s per-frame step as an
    ODE): the propeller RPM, from engine minus
    propeller torque over the propeller's ``ixx`` (``FGPropeller::Calculate``'s per-frame
    step as an ODE), and the manifold pressure (Pa), following its target with the file's
    ``man-press-lag`` (``FGPiston::doMAP``'s per-frame lag as an ODE; JSBSim sets it at once
    where the lag is below its time step). The power is ``FGPiston``'s (air flow,
    mixture, friction and pumping losses); the propeller's thrust and power from its
    ``C_THRUST``, ``C_POWER`` (and ``CT_MACH``, ``CP_MACH``) tables of the advance ratio
    (and of the blade angle, variable pitch);
    the force acts along the thruster's axis at its location shifted by the P-factor, and
    the moment adds the engine's torque reaction and JSBSim's gyroscopic term. Inputs:
    ``fcs/throttle-cmd-norm[i]`` and ``fcs/mixture-cmd-norm[i]`` (default 1), setting
    ``fcs/throttle-pos-norm[i]``, ``fcs/mixture-pos-norm[i]`` unless the FCS does. At rest
    (`state_from`, `fcs_at_rest`, trim) the RPM balances engine and propeller power, as
    JSBSim's ``GetSteadyState`` after ``propulsion/set-running`` (with a governor: at the
    governed RPM, or the blade angle at an end of its range). Temperatures (CHT, EGT,
    oil) are not modelled (nothing in the thrust reads them; a file that does is refused
    at the read), nor superchargers or feathering (refused).

    **Turboprop engines.** Each ``<engine>`` with a ``turboprop_engine`` and a ``propeller``
    (`TurboProp`, equations in ``jaxaero.jsbsim._turboprop``) runs from the start; its
    state is ``(RPM_p, N1)``, with a constant-speed propeller ``(RPM_p, N1, β)``: N1 follows
    the throttle's target with ``n1idle_max_delay`` (JSBSim's per-frame ``ExpSeek``, exactly,
    as an ODE), the power is ``EnginePowerRPM_N1 · EnginePowerVC`` up to ``maxpower``, and
    the propeller is the piston engine's. Not modelled: the torque limiter
    (``ielumaxtorque``; with ``load(..., torque_limit="stop")``, the default, a flight ends
    with ``"model_limit"`` where it would act: `limits`), reverse, feathering, start and
    cut-off, the temperatures.
    """

    aircraft: Aircraft
    earth: AbstractEarth
    atmosphere: AbstractAtmosphere
    input_defaults: tuple = eqx.field(static=True)
    reads: frozenset = eqx.field(static=True)  # every property the file reads from outside
    name: str = eqx.field(static=True)
    file: str = eqx.field(static=True)
    alphadot: str = eqx.field(static=True)
    rest_loop: str = eqx.field(static=True, default="")
    forces_read_rates: tuple = eqx.field(static=True, default=(False, False))
    #: The indices of the turboprops whose torque limit ends a flight (`limits`;
    #: ``load(..., torque_limit="stop")`` and ``ielumaxtorque > 0``).
    torque_limited: tuple = eqx.field(static=True, default=())
    external: ExternalReactions | None = None
    eyepoint_ft: jnp.ndarray | None = None  # body axes from the c.g.; where the file reads
    norm_gain: float = 1.0
    max_sideslip: float = 1.3962634015954636  # 80°
    min_airspeed: float = 1.0
    initial_keywords: ClassVar[tuple[str, ...]] = POSITION_VELOCITY_KEYWORDS + tuple(
        k for k in ATTITUDE_KEYWORDS if k != "throttle"
    )
    starts_at_rest: ClassVar[bool] = False
    input_names = property(lambda self: tuple(k for k, _ in self.input_defaults))  # type: ignore

    # -- inputs -------------------------------------------------------------------------
    def default_inputs(self) -> dict:
        return {k: jnp.asarray(v) for k, v in self.input_defaults}

    def _commands(self, given) -> dict:
        if isinstance(given, JSBSimInputs):
            given = given.commands
        if not isinstance(given, dict):
            raise ValueError(
                "controls of a jaxaero.jsbsim model must return a dict of JSBSim properties, "
                f"e.g. {{'fcs/elevator-cmd-norm': -0.1}}; got {type(given).__name__}."
            )
        unknown = sorted(set(given) - set(self.input_names))
        if unknown:
            raise ValueError(
                f"{self.file!r}: {', '.join(map(repr, unknown))} not inputs of this aircraft; "
                f"its inputs are {', '.join(self.input_names)}."
            )
        out = self.default_inputs()
        out.update({k: jnp.asarray(v) for k, v in given.items()})
        return out

    # -- properties ---------------------------------------------------------------------
    def state_properties(
        self, alpha, beta, ctx, rates_a, omega_eb_b, dcm_o_b, q_o_b, omega_ib_b=None
    ) -> dict:
        """JSBSim's flight-state properties (its names and units) at one evaluation
        (``omega_ib_b``: the inertial body rates, rad/s; default ``omega_eb_b``)."""
        omega_ib_b = omega_eb_b if omega_ib_b is None else omega_ib_b
        m = self.aircraft.aero.metrics
        vt = ctx.airspeed / FT
        qbar = ctx.dynamic_pressure / (LBF / FT**2)
        h = ctx.altitude / FT
        rp = self.aircraft.aero.rp_body_ft
        yaw, pitch, roll = euler_from_quat(q_o_b)
        props = air_data_properties(
            alpha, beta, qbar, vt, ctx.mach,
            m["metrics/Sw-sqft"], m["metrics/bw-ft"], m["metrics/cbarw-ft"],
        )  # fmt: skip
        v_k_b = rmatvec3(dcm_o_b, ctx.wind.velocity_o) / FT  # Earth-relative, ft/s
        v_k_o = ctx.wind.velocity_o / FT
        vc = calibrated_airspeed_fps(ctx.mach, ctx.air.pressure / (LBF / FT**2))
        ve = jnp.sqrt(2.0 * qbar / STD_SL_DENSITY)  # FGAuxiliary's veas
        t_r, rho = ctx.air.temperature * 1.8, ctx.air.density / (SLUG / FT**3)
        kinematic_viscosity = SUTHERLAND_BETA * t_r**1.5 / (SUTHERLAND_T + t_r) / rho
        props.update({
            "velocities/vc-fps": vc,
            "velocities/vc-kts": vc * FPS_TO_KTS,
            "velocities/ve-fps": ve,
            "velocities/ve-kts": ve * FPS_TO_KTS,
            "aero/Re": vt * m["metrics/cbarw-ft"] / kinematic_viscosity,
            "velocities/vg-fps": jnp.sqrt(v_k_o[0] ** 2 + v_k_o[1] ** 2),
            "velocities/u-fps": v_k_b[0],
            "velocities/v-fps": v_k_b[1],
            "velocities/w-fps": v_k_b[2],
            "aero/h_b-cg-ft": h / m["metrics/bw-ft"],
            "aero/h_b-mac-ft": (h - matvec3(dcm_o_b, rp)[2]) / m["metrics/bw-ft"],
            "velocities/p-aero-rad_sec": rates_a[0],
            "velocities/q-aero-rad_sec": rates_a[1],
            "velocities/r-aero-rad_sec": rates_a[2],
            "velocities/p-rad_sec": omega_eb_b[0],
            "velocities/q-rad_sec": omega_eb_b[1],
            "velocities/r-rad_sec": omega_eb_b[2],
            "atmosphere/rho-slugs_ft3": ctx.air.density / (SLUG / FT**3),
            "atmosphere/sigma": ctx.air.density / self.atmosphere(0.0).density,
            "atmosphere/density-altitude": density_altitude_ft(ctx.air.density),
            "atmosphere/P-psf": ctx.air.pressure / (LBF / FT**2),
            "atmosphere/T-R": ctx.air.temperature * 1.8,
            "atmosphere/a-fps": ctx.air.speed_of_sound / FT,
            "propulsion/pt-lbs_sqft": pitot_total_pressure(
                ctx.mach, ctx.air.pressure / (LBF / FT**2)
            ),
            "velocities/pi-rad_sec": omega_ib_b[0],
            "velocities/qi-rad_sec": omega_ib_b[1],
            "velocities/ri-rad_sec": omega_ib_b[2],
            "position/h-sl-ft": h,
            "position/h-agl-ft": h,
            "attitude/phi-rad": roll,
            "attitude/theta-rad": pitch,
            "attitude/psi-rad": yaw,
            "attitude/roll-rad": roll,
            "attitude/pitch-rad": pitch,
            "attitude/heading-true-rad": yaw,
        })  # fmt: skip
        props.update(m)
        return props

    # -- dynamics -----------------------------------------------------------------------
    @property
    def engines(self) -> tuple:
        """The engines (`Turbine`, `Piston`: each the definition of its ``thrust-lbs``), in
        order."""
        kinds = (Turbine, Piston, TurboProp)
        found = [d for d in self.aircraft.aero.fcs.values() if isinstance(d, kinds)]
        return tuple(sorted(found, key=lambda e: e.index))

    @property
    def dynamic(self) -> tuple:
        """``(property, component)`` of each FCS component with a state, by property."""
        return tuple(
            sorted(
                (k, c)
                for k, c in self.aircraft.aero.fcs.items()
                if isinstance(c, DynamicComponent) and c.size > 0
            )
        )

    def _given(self, state: SixDofState, rest: str) -> dict:
        """The FCS and engine states as environment values; ``rest="all"``: only the FCS
        integrals (the rest at rest), ``"engines"``: the FCS states, no engine states."""
        out = {}
        if self.dynamic:
            states = self._check_states(state, "fcs")
            for k, c in self.dynamic:
                x = states[k] if rest != "all" else c.kept_at_rest(states[k])
                if x is not None:
                    out[c.key] = x
        if self.engines and not rest:
            states = self._check_states(state, "engines")
            out.update({e.key: states[e.prefix] for e in self.engines})
        return out

    def _check_states(self, state: SixDofState, which: str) -> dict:
        """``state.engine[which]`` (``"fcs"`` or ``"engines"``), refused unless it holds
        this model's states."""
        held = state.engine.get(which) if isinstance(state.engine, dict) else None
        if which == "fcs":
            want = {k: (c.size,) for k, c in self.dynamic}
        else:
            want = {e.prefix: (e.size,) for e in self.engines}
        have = None if held is None else {k: jnp.shape(v) for k, v in held.items()}
        if have != want:
            what = "FCS" if which == "fcs" else "engine"
            raise ValueError(
                f"{self.file!r}: the state must hold the {what} states in "
                f"state.engine[{which!r}] ({want}); it holds {have}. Build it with "
                "initial_state(...) or initial_state_from_jsbsim(...)."
            )
        return held

    def _rate_properties(self, alpha_dot, beta_dot) -> dict:
        """``aero/alphadot-rad_sec`` … from α̇, β̇ (rad/s)."""
        rates = {"alpha": alpha_dot, "beta": beta_dot}
        return {k: rates[w] * scale for k, (w, scale) in RATE_PROPERTIES.items()}

    def _forces_and_rate_derivative(self, ctx, environment, forces, dcm_b_a):
        """``translational``'s force function where the forces read α̇, β̇: the force (Ā
        axes, N) at α̇ = β̇ = 0 and, in the aux, ``(None, None, force_b, omega_ob_b,
        rates_a, d_force_b)`` with ``d_force_b = ∂F_B/∂(α̇, β̇)`` (3×2, N s/rad) from one
        forward-mode pass (``jacfwd``: the primal once, the tangents only through what
        reads the rates)."""

        def at(x):
            env, omega_ob_b, rates_a = environment(ctx, self._rate_properties(x[0], x[1]))
            force_b = forces(env)[1]
            return force_b, (force_b, omega_ob_b, rates_a)

        x0 = jnp.zeros(2, ctx.airspeed.dtype)
        d_force_b, (force_b, omega_ob_b, rates_a) = eqx.filter_jacfwd(at, has_aux=True)(x0)
        return rmatvec3(dcm_b_a, force_b), (None, None, force_b, omega_ob_b, rates_a, d_force_b)

    def _fixed_point_rates(self, tr, state, dcm_b_a, omega_ob_b, d_force_b):
        """The ``AngleRates`` at the fixed point ``x = g(x)``, ``x = (α̇, β̇)``, ``g`` the
        translational equations' α̇, β̇ (``angle_rates``) with the forces at ``x``: ``tr``
        holds the forces at ``x = 0`` (``g(0)``), ``d_force_b`` their derivative in ``x``
        (`_forces_and_rate_derivative`). ``g`` is affine in the force, so that
        ``g(x) ≈ g(0) + G x``, ``G = (∂g/∂a_Ā) M_ĀB (∂F_B/∂x)/m``, and
        ``x = (I − G)⁻¹ g(0)``: exact where the forces are affine in α̇, β̇, one Newton
        step from 0 otherwise."""

        def rates_of(accel_abar):
            r = angle_rates(tr._replace(accel_abar=accel_abar), state, dcm_b_a, omega_ob_b)
            return jnp.stack([r.alpha, r.beta]), r

        d_rates, first = eqx.filter_jacfwd(rates_of, has_aux=True)(tr.accel_abar)
        g = d_rates @ (dcm_b_a.T @ d_force_b) / self.aircraft.mass  # 2×2
        a, b, c, d = 1.0 - g[0, 0], -g[0, 1], -g[1, 0], 1.0 - g[1, 1]
        det = a * d - b * c
        alpha_dot = (d * first.alpha - b * first.beta) / det
        beta_dot = (a * first.beta - c * first.alpha) / det
        return first._replace(alpha=alpha_dot, beta=beta_dot)

    def _evaluate(self, t, state: SixDofState, wind, controls, rest: str = ""):
        """One evaluation; the last element of ``tr.aux`` is the rates of the FCS and
        engine states (``{"fcs": ..., "engines": ...}``, the keys the model has), or with
        ``rest="all"`` (the FCS states other than integrals and the engine states left
        out, i.e. at rest) their rest values; ``rest="engines"``: the FCS states as given,
        the engines' rest values.

        Order: the forces (the lift axes first, then ``aero/cl-squared``, then the other
        axes), the translational equations, α̇ and β̇ from them (``alphadot='model'``),
        the moments and the FCS rates. Where the forces read α̇ or β̇
        (``forces_read_rates``), the forces are evaluated at α̇ = β̇ = 0 with their
        derivative in (α̇, β̇) (`_forces_and_rate_derivative`), α̇ and β̇ are the fixed
        point of forces → translational equations → α̇, β̇ (`_fixed_point_rates`: exact for
        forces affine in α̇, β̇, one Newton step otherwise), and the forces are evaluated
        again there; every consumer (state derivative, moments, FCS, ``JSBSimInputs.aero``)
        sees that α̇, β̇ (see `JSBSimModel`)."""
        commands = self._commands(controls(t, state))
        given = self._given(state, rest)
        dcm_o_abar = dcm_from_quat_normalized(state.q_o_abar)
        dcm_b_a = dcm_b_abar(state.alpha, state.beta)
        dcm_b_o = matmul3_nt(dcm_b_a, dcm_o_abar)
        q_o_b = quat_mul(quat_mul(state.q_o_abar, quat_z(-state.beta)), quat_y(state.alpha))
        aero = self.aircraft.aero
        definitions = {**aero.functions, **aero.fcs}
        engines = self.engines
        model_rates = self.alphadot == "model"
        two_pass = model_rates and self.forces_read_rates[1 if rest == "all" else 0]

        def environment(ctx, rates: dict):
            omega_eb_b = state.body_rates - matvec3(dcm_b_o, ctx.earth_rate_o)
            omega_ob_b = omega_eb_b - matvec3(dcm_b_o, ctx.transport_rate_o)
            rates_a = aerodynamic_rates(omega_eb_b, dcm_b_o, ctx.wind.rotation_o)
            props = self.state_properties(
                state.alpha,
                state.beta,
                ctx,
                rates_a,
                omega_eb_b,
                dcm_b_o.T,
                q_o_b,
                state.body_rates,
            )
            env = Environment({**props, **rates, **commands, **given}, definitions)
            return env, omega_ob_b, rates_a

        def forces(env):
            force_rp, force_cg = aero.evaluate_forces(env)
            thrust = sum((e.force_moment(env)[0] for e in engines), jnp.zeros(3))
            if self.external is not None:
                thrust = thrust + self.external.force_moment(env, dcm_b_o, dcm_b_a)[0]
            return force_rp, (force_rp + force_cg + thrust) * LBF

        zero = jnp.zeros_like(state.alpha)
        first_rates = {}
        if self.alphadot == "zero":
            first_rates = self._rate_properties(zero, zero)

        def force_fn(ctx):
            if two_pass:  # at α̇ = β̇ = 0, with ∂F_B/∂(α̇, β̇) (one forward pass, 2 tangents)
                return self._forces_and_rate_derivative(ctx, environment, forces, dcm_b_a)
            env, omega_ob_b, rates_a = environment(ctx, first_rates)
            force_rp, force_b = forces(env)
            return rmatvec3(dcm_b_a, force_b), (env, force_rp, force_b, omega_ob_b, rates_a, None)

        tr = translational(
            self, t, state.position, state.airspeed, dcm_o_abar, force_fn, wind, rotation=True
        )
        env, force_rp, force_b, omega_ob_b, rates_a, d_force_b = tr.aux
        if model_rates:
            rates = angle_rates(tr, state, dcm_b_a, omega_ob_b)
            if two_pass:  # the fixed point α̇ = g(α̇), then the forces there
                rates = self._fixed_point_rates(tr, state, dcm_b_a, omega_ob_b, d_force_b)
            values = self._rate_properties(rates.alpha, rates.beta)
            if two_pass:
                env, _, _ = environment(tr.context, values)
                force_rp, new_force_b = forces(env)
                change = rmatvec3(dcm_b_a, new_force_b - force_b)
                tr = tr._replace(
                    accel_abar=tr.accel_abar + change / self.aircraft.mass,
                    force_abar=tr.force_abar + change,
                )
                force_b = new_force_b
            else:  # exact: the forces do not read them
                env.values.update(values)
        moment = aero.evaluate_moments(env, force_rp)
        moment = moment + sum((e.force_moment(env)[1] for e in engines), jnp.zeros(3))
        if self.external is not None:
            moment = moment + self.external.force_moment(env, dcm_b_o, dcm_b_a)[1]
        moment_b = moment * (LBF * FT)
        if self.eyepoint_ft is not None:  # the pilot's load factors, from these F and M
            omega_dot = rotational_acceleration(self.aircraft, state.body_rates, moment_b)
            specific = force_b / self.aircraft.mass / FT
            loads = pilot_load_factors(
                specific, state.body_rates, omega_dot, self.eyepoint_ft, G_FT
            )
            env.values.update(loads)
        fcs = {k: env.get(k) for k in aero.fcs}
        extra = {}
        if self.dynamic and rest == "all":
            extra["fcs"] = {k: c.rest_state(env, given.get(c.key)) for k, c in self.dynamic}
        elif self.dynamic:
            extra["fcs"] = {k: c.derivative(given[c.key], env) for k, c in self.dynamic}
        if engines and rest:
            extra["engines"] = {e.prefix: e.rest_state(env) for e in engines}
        elif engines:
            extra["engines"] = {e.prefix: e.derivative(given[e.key], env) for e in engines}
        computed = ("aero/cl-squared", *RATE_PROPERTIES, *PILOT_PROPERTIES)
        published = [e.function(n) for e in engines for n in e.published]
        applied = JSBSimInputs(
            commands,
            fcs,
            {k: env.values[k] for k in computed if k in env.values},
            {k: env.get(k) for k in published},
        )
        return (
            dcm_b_a,
            q_o_b,
            tr._replace(aux=(force_b, moment_b, omega_ob_b, rates_a, applied, extra)),
        )

    def vector_field(self, t, state: SixDofState, wind, controls) -> SixDofState:
        dcm_b_a, _, tr = self._evaluate(t, state, wind, controls)
        _, moment_b, omega_ob_b, _, _, rates = tr.aux
        extra = rates or None
        return sequential_derivative(self, state, tr, dcm_b_a, moment_b, omega_ob_b, extra)

    def outputs(self, t, state: SixDofState, wind, controls) -> Outputs:
        _, q_o_b, tr = self._evaluate(t, state, wind, controls)
        force_b, _, _, rates_a, applied, _ = tr.aux
        return model_outputs(
            self,
            tr,
            state.position,
            state.airspeed,
            state.alpha,
            state.beta,
            euler_from_quat(state.q_o_abar),
            applied,
            force_b,
            load_factor=-force_b[2] / (self.aircraft.mass * G0),
            body_rates=state.body_rates,
            euler=euler_from_quat(q_o_b),
            aero_rates_b=rates_a,
            aero_in_range=jnp.ones((), bool),
        )

    def state_from(self, condition: InitialCondition) -> SixDofState:
        """The state at ``condition``; the FCS and engine states at rest for the default
        inputs (calm air, t = 0; where the FCS has a loop through filters, its states at 0
        and the engines at rest for them, see `fcs_at_rest`)."""
        c = condition
        state = SixDofState(c.position, c.airspeed, c.q_o_abar, c.alpha, c.beta, c.omega_ib_b)
        if not self.dynamic and not self.engines:
            return state
        dtype = c.airspeed.dtype
        extra = {}
        if self.dynamic:
            extra["fcs"] = {k: jnp.zeros((comp.size,), dtype) for k, comp in self.dynamic}
        if self.engines:
            extra["engines"] = {e.prefix: jnp.zeros((e.size,), dtype) for e in self.engines}
        state = dataclasses.replace(state, engine=extra)
        if self.rest_loop:
            return self._engines_at_rest(state, lambda t, y: {}, Calm(), 0.0)
        return self.fcs_at_rest(state, {})

    def propulsion_properties(self, properties: dict) -> dict:
        """The engines' forces at given JSBSim property values, without integration (to
        check the engine models along a JSBSim flight): ``properties`` (JSBSim's names,
        ``[0]`` optional) gives each engine's state (a turbine's ``propulsion/engine[i]/n1``
        and ``n2``, a piston's ``propeller-rpm`` and ``map-pa``) and what the engines read
        (``fcs/throttle-pos-norm[i]``, ``velocities/mach``, ``atmosphere/density-altitude``,
        ``atmosphere/P-psf``, ``velocities/u-aero-fps`` …). Returns each engine's published
        properties (``thrust-lbs``; a piston's ``power-hp``, ``propeller-torque-ftlb`` …)
        and the total ``forces/fb[xyz]-prop-lbs`` (body axes, lbf) and
        ``moments/[lmn]-prop-lbsft`` (about the c.g., lbf ft), as JSBSim names them."""
        given = {normalise(k): jnp.asarray(v) for k, v in properties.items()}
        for e in self.engines:
            given[e.key] = e.state_from_properties(given)
        aero = self.aircraft.aero
        env = Environment(given, {**aero.functions, **aero.fcs})
        out = {e.function(n): env.get(e.function(n)) for e in self.engines for n in e.published}
        force = sum((e.force_moment(env)[0] for e in self.engines), jnp.zeros(3))
        moment = sum((e.force_moment(env)[1] for e in self.engines), jnp.zeros(3))
        out.update({f"forces/fb{a}-prop-lbs": force[i] for i, a in enumerate("xyz")})
        out.update({f"moments/{a}-prop-lbsft": moment[i] for i, a in enumerate("lmn")})
        return out

    def flight_properties(self, state: SixDofState, wind=None, t=0.0) -> dict:
        """JSBSim's flight-state properties (``STATE_PROPERTIES``, `state_properties`: its
        names and units, e.g. ``velocities/vc-kts``, ``velocities/u-fps``), without forces
        (to check them along a JSBSim flight).

        **Arguments:**

        - ``state``: a ``SixDofState`` of this model.
        - ``wind``: the wind field (default calm air): ``u-fps`` … are Earth-relative,
          ``u-aero-fps`` … air-relative.
        - ``t``: the time (s), for a time-dependent wind.

        **Returns:** a dict property -> value.
        """
        wind = Calm() if wind is None else wind
        dcm_o_abar = dcm_from_quat_normalized(state.q_o_abar)
        dcm_b_o = matmul3_nt(dcm_b_abar(state.alpha, state.beta), dcm_o_abar)
        q_o_b = quat_mul(quat_mul(state.q_o_abar, quat_z(-state.beta)), quat_y(state.alpha))

        def force_fn(ctx):
            omega_eb_b = state.body_rates - matvec3(dcm_b_o, ctx.earth_rate_o)
            rates_a = aerodynamic_rates(omega_eb_b, dcm_b_o, ctx.wind.rotation_o)
            props = self.state_properties(
                state.alpha, state.beta, ctx, rates_a, omega_eb_b, dcm_b_o.T, q_o_b,
                state.body_rates,
            )  # fmt: skip
            return jnp.zeros(3, state.airspeed.dtype), props

        pos, v = state.position, state.airspeed
        return translational(self, t, pos, v, dcm_o_abar, force_fn, wind, rotation=True).aux

    def external_properties(self, state: SixDofState, inputs=None) -> dict:
        """The ``<external_reactions>`` at ``state`` (calm air: the wind axes of its α, β)
        and ``inputs`` (a dict with the magnitudes ``external_reactions/<name>/magnitude``
        …, missing ones 0), as JSBSim names them: ``forces/fb[xyz]-external-lbs`` (body
        axes, lbf) and ``moments/[lmn]-external-lbsft`` (about the c.g., lbf ft); all 0 for
        an aircraft without them."""
        zero = jnp.zeros(3)
        force, moment = zero, zero
        if self.external is not None:
            env = Environment(self._commands({} if inputs is None else inputs), {})
            dcm_o_abar = dcm_from_quat_normalized(state.q_o_abar)
            dcm_b_a = dcm_b_abar(state.alpha, state.beta)
            dcm_b_o = matmul3_nt(dcm_b_a, dcm_o_abar)
            force, moment = self.external.force_moment(env, dcm_b_o, dcm_b_a)
        out = {f"forces/fb{a}-external-lbs": force[i] for i, a in enumerate("xyz")}
        out.update({f"moments/{a}-external-lbsft": moment[i] for i, a in enumerate("lmn")})
        return out

    @property
    def fcs_value_properties(self) -> tuple:
        """What `fcs_from_values` reads: each FCS state's component (its property) and the
        properties its input and coefficients read, sorted."""
        names = set()
        for k, c in self.dynamic:
            names.add(k)
            names.update(p.name for p in c.reads())
        return tuple(sorted(names))

    def fcs_from_values(self, state: SixDofState, values: dict) -> SixDofState:
        """``state`` with its FCS states set from the components' values, e.g. JSBSim's
        after its trim, where the FCS has no one-pass rest (``rest_loop``; see `JSBSimModel`).
        ``values``: property -> value for every name of `fcs_value_properties` (JSBSim's
        ``fdm[name]``). Each state is the one whose value is the given one with the given
        input, in steady motion (``DynamicComponent.state_from_value``: a kinematic or an
        actuator at its value, a pid's integral its value less ``kp`` times its input, its
        derivative term 0); the other parts of ``state`` are kept.

        **Arguments:**

        - ``state``: a ``SixDofState`` of this model (its ``engine["fcs"]`` replaced).
        - ``values``: a dict property -> value with every name of `fcs_value_properties`;
          a missing one is refused by name, a second-order filter (whose state is two
          values) by its element.

        **Returns:** the state with the FCS states set.
        """
        if not self.dynamic:
            return state
        missing = sorted(set(self.fcs_value_properties) - set(values))
        if missing:
            raise ValueError(
                f"{self.file!r}: fcs_from_values needs the values of {', '.join(missing)} "
                "(fcs_value_properties lists them)."
            )
        env = Environment({k: jnp.asarray(v) for k, v in values.items()}, {})
        dtype = state.airspeed.dtype
        fcs = {k: jnp.asarray(c.state_from_value(values[k], env), dtype) for k, c in self.dynamic}
        return dataclasses.replace(state, engine={**state.engine, "fcs": fcs})

    def _engines_at_rest(self, state, controls, wind, t) -> SixDofState:
        if not self.engines:
            return state
        _, _, tr = self._evaluate(t, state, wind, controls, rest="engines")
        dtype = state.airspeed.dtype
        engines = {k: jnp.asarray(v, dtype) for k, v in tr.aux[-1]["engines"].items()}
        return dataclasses.replace(state, engine={**state.engine, "engines": engines})

    def fcs_at_rest(self, state: SixDofState, controls, wind=None, t=0.0) -> SixDofState:
        """``state`` with its FCS and engine states at rest (their rates 0) for
        ``controls`` (a dict of inputs, a `JSBSimInputs` or ``(t, state) -> dict``) at time
        ``t`` in ``wind`` (default calm air): filters and actuators at their steady state
        for their input, kinematic transitions at their target, spools at their targets
        for the throttle; the integrals of ``pid`` and ``integrator`` are kept as they are
        in ``state`` (they have no rest). Exact for feed-forward chains of components
        (evaluated at rest one after another); refused where a loop of properties runs
        through filters (``rest_loop``)."""
        if not self.dynamic and not self.engines:
            return state
        if self.rest_loop:
            raise ValueError(
                f"{self.rest_loop}: a loop of FCS properties runs through components with a "
                "state, so their rest is not one evaluation; jaxaero.jsbsim cannot put this "
                "FCS at rest (give its states in state.engine['fcs'])."
            )
        if not callable(controls):
            given = controls

            def controls(t, y):
                return given

        wind = Calm() if wind is None else wind
        _, _, tr = self._evaluate(t, state, wind, controls, rest="all")
        dtype = state.airspeed.dtype
        states = {
            which: {k: jnp.asarray(v, dtype) for k, v in values.items()}
            for which, values in tr.aux[-1].items()
        }
        return dataclasses.replace(state, engine=states)

    def check_state(self, state: SixDofState) -> SixDofState:
        if self.dynamic:
            self._check_states(state, "fcs")
        if self.engines:
            self._check_states(state, "engines")
        q = check_unit_quaternion(state.q_o_abar, "q_o_abar")
        v = check_airspeed(state.airspeed, self.min_airspeed, type(self).__name__)
        b = eqx.error_if(
            state.beta,
            ~(jnp.abs(state.beta) < self.max_sideslip),
            "initial state: |beta| must be below max_sideslip (the model is singular at 90°).",
        )
        return eqx.tree_at(lambda s: (s.q_o_abar, s.airspeed, s.beta), state, (q, v, b))

    def event(self):
        def cond(t, y):
            return jnp.minimum(
                jnp.cos(y.beta) - np.cos(self.max_sideslip), y.airspeed - self.min_airspeed
            )

        return cond

    def _torque_limited(self) -> tuple:
        return tuple(e for e in self.engines if e.index in self.torque_limited)

    def limits(self, t, state: SixDofState, wind, controls):
        """Each torque-limited turboprop's margin ``(ielumaxtorque - |Q|)/ielumaxtorque``,
        ``Q`` its ``propeller-torque-ftlb`` (the engine model's, at this state and these
        inputs): where it falls through 0, JSBSim's torque limiter (IELU, not modelled:
        ``jaxaero.jsbsim._turboprop``) would start to take the throttle, and the flight
        ends (``"model_limit"``); ``None`` without such engines (``torque_limited``)."""
        engines = self._torque_limited()
        if not engines:
            return None
        torque = jnp.stack(self._propeller_torques(t, state, wind, controls, engines))
        limit = jnp.stack([e.ielu_max_torque for e in engines])
        return (limit - jnp.abs(torque)) / limit

    def _propeller_torques(self, t, state, wind, controls, engines) -> list:
        """Each engine's ``propeller-torque-ftlb`` at ``(t, state)``: the engine model's
        (``evaluate``), on the flight-state properties, the inputs and the FCS and engine
        states (`flight_properties`, `_commands`, `_given`), without the forces and
        moments that `_evaluate` also computes (traced again in the event, they doubled
        the time to lower the pc7's flight: 46 s with them, 23 s without, 15-20 s with no
        limit), unless an engine reads what only they give (the α̇ or load-factor
        properties: then through `_evaluate`, the same torque)."""
        aero = self.aircraft.aero
        try:
            given = {**self.flight_properties(state, wind, t), **self._commands(controls(t, state))}
            env = Environment({**given, **self._given(state, "")}, {**aero.functions, **aero.fcs})
            return [e.evaluate(env)["propeller-torque-ftlb"] for e in engines]
        except KeyError:
            _, _, tr = self._evaluate(t, state, wind, controls)
            return [tr.aux[4].propulsion[e.function("propeller-torque-ftlb")] for e in engines]

    def limit_message(self, margins=None) -> str:
        """Which turboprop reached its torque limit (with ``margins``, the `limits` where
        the flight stopped: its torque and limit), and what to do."""
        engines = self._torque_limited()
        if margins is None:
            which = ", ".join(f"engine {e.index} ({e.prefix})" for e in engines)
            reached = f"the propeller torque of {self.name}'s {which} reached its ielumaxtorque"
        else:
            i = int(np.argmin(margins))
            e, limit = engines[i], float(engines[i].ielu_max_torque)
            reached = (
                f"the propeller torque of {self.name}'s engine {e.index} ({e.prefix}) is "
                f"{limit * (1.0 - float(margins[i])):.6g} ft lbf, at or above its "
                f"ielumaxtorque {limit:.6g} ft lbf"
            )
        return (
            f"{reached}, where JSBSim's torque limiter (IELU), which jaxaero.jsbsim does not "
            "model, would cut the throttle; lower the throttle, or load the aircraft with "
            "jaxaero.jsbsim.load(..., torque_limit='ignore') to fly on without the limiter "
            "(unlike JSBSim above the limit)"
        )

    # -- trim ---------------------------------------------------------------------------
    def trim_unknowns(self) -> dict:
        """One input per axis that the file reads: the pilot command where the FCS reads
        it, else the surface position itself (a file without FCS)."""
        axes = (
            ("fcs/elevator-cmd-norm", "fcs/elevator-pos-rad"),
            ("fcs/aileron-cmd-norm", "fcs/right-aileron-pos-rad", "fcs/left-aileron-pos-rad"),
            ("fcs/rudder-cmd-norm", "fcs/rudder-pos-rad"),
        )
        out = {}
        for names in axes:
            used = [n for n in names if n in self.reads and n in self.input_names]
            if used:
                out[used[0]] = 0.0
        if self._throttles():
            out["fcs/throttle-cmd-norm"] = 0.5
        return out

    def _throttles(self) -> tuple:
        """Each engine's throttle command that is an input of the model."""
        names = (indexed("fcs/throttle-cmd-norm", e.index) for e in self.engines)
        return tuple(n for n in names if n in self.input_names)

    def trim_inputs(self, values) -> dict:
        """The trim's inputs: the trimmed throttle (``fcs/throttle-cmd-norm``) is every
        engine's (as JSBSim's trim sets them all)."""
        out = {n: values[n] for n in self.trim_unknowns()}
        if "fcs/throttle-cmd-norm" in out:
            out.update({n: out["fcs/throttle-cmd-norm"] for n in self._throttles()})
        return out

    def trim_state(self, t, state, inputs, wind) -> SixDofState:
        """``state`` with the FCS at rest for the trimmed ``inputs`` (`fcs_at_rest`;
        integrals as they are): ``jaxaero.trim``'s ``result.state`` is ready to fly."""
        return self.fcs_at_rest(state, inputs, wind, t)

    def trim_residual(self, t, state, inputs, wind, turn_rate):
        """The steady-flight residual with the FCS at rest for ``inputs`` (`trim_state`)."""
        state = self.trim_state(t, state, inputs, wind)
        d = self.vector_field(t, state, wind, lambda t, y: inputs)
        return jnp.concatenate([jnp.stack([d.airspeed, d.alpha, d.beta]), d.body_rates])

    # -- JSBSim initial conditions -------------------------------------------------------
    def initial_state_from_jsbsim(self, ic, *, wind=None, controls=None) -> SixDofState:
        """The state at a JSBSim initial condition: a dict of ``ic/`` properties, or the
        path of a JSBSim initialisation file (``reset00.xml``; see `read_reset`).

        Position: ``ic/geod-alt-ft`` (geodetic height) or ``ic/h-sl-ft`` (taken as the
        geodetic height; JSBSim measures it along the radius, about 0.1 ft apart at mid
        latitudes), ``ic/lat-geod-deg|rad``, ``ic/long-gc-deg|rad``. Speed: ``ic/vt-fps``,
        ``ic/vt-kts``, ``ic/vc-kts`` (calibrated, subsonic), ``ic/mach`` (all relative to
        the air), or the body-axis ``ic/u-fps``, ``ic/v-fps``, ``ic/w-fps`` (kinematic).
        Attitude: ``ic/psi-true-deg|rad``, ``ic/theta-deg|rad``, ``ic/phi-deg|rad`` with
        ``ic/alpha-deg|rad``, ``ic/beta-deg|rad``; ``ic/gamma-deg|rad`` instead of theta
        when φ = β = 0 (then θ = α + γ). Rates: ``ic/p-rad_sec``, ``ic/q-rad_sec``,
        ``ic/r-rad_sec`` (body rates relative to the Earth, as JSBSim's). Any other
        property is refused by name.

        The FCS states are at rest (`fcs_at_rest`) for ``controls`` (default: the default
        inputs) in ``wind``. JSBSim itself starts its filters, integrators and kinematic
        transitions at 0 and its actuators at their first input (``run_ic``); for zero
        commands the two agree.
        """
        state = self.initial_state(**initial_keywords(self, ic), wind=wind)
        if controls is None and wind is None:
            return state
        if self.rest_loop:
            given = {} if controls is None else controls
            call = given if callable(given) else (lambda t, y: given)
            return self._engines_at_rest(state, call, Calm() if wind is None else wind, 0.0)
        if self.dynamic or self.engines:
            state = self.fcs_at_rest(state, {} if controls is None else controls, wind)
        return state
