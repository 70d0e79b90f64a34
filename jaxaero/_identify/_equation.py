"""Equation error: linear regression of measured force and moment coefficients.

From the measured states alone (no simulation; Klein & Morelli, *Aircraft System
Identification*, ch. 5):

- dynamic pressure ``q̄ = ½ ρ(h) V²`` (the model's atmosphere at the measured altitude),
  thrust ``T`` from the aircraft's propulsion model at the logged throttle;
- body force coefficients from the accelerometers (specific force ``a``):
  ``C_X = (m a_x − T)/(q̄ S)``, ``C_Y = m a_y/(q̄ S)``, ``C_Z = m a_z/(q̄ S)``, and the
  wind-axis ``(−C_D, C_Y, −C_L) = M_ĀB (C_X, C_Y, C_Z)``; for a log without
  accelerometers (``ax``, ``ay``, ``az`` not all there), the specific force from the
  measured states instead: ``a = V̇_B + ω × V_B − g_B`` with ``V_B = V (cos α cos β,
  sin β, sin α cos β)`` differentiated as the rates are (below) and ``g_B`` from roll and
  pitch (a flat Earth's gravity at the origin, calm or steady air: the air-relative
  velocity then turns as the kinematic one). Differentiation smears fast motion, so
  these force coefficients are start values like the moments', not the exact ones
  accelerometers give;
- moment coefficients from Euler's equation with body rates differentiated
  numerically (Savitzky–Golay, quadratic, over about 0.2 s):
  ``M = I ω̇ + ω × (I ω + h)``, referred to the aerodynamic reference point
  (``+ cg × F_aero``), ``C_l = L/(q̄ S b)``, ``C_m = M/(q̄ S c̄)``, ``C_n = N/(q̄ S b)``;
- regressors of ``LinearAero``: ``C_L`` on (1, α, q̂, δe); ``C_D`` on (1, C_L²) with the
  measured ``C_L``; ``C_Y`` on (β, p̂, r̂, δr); ``C_l``, ``C_n`` on (β, p̂, r̂, δa, δr);
  ``C_m`` on (1, α, q̂, δe); hats as in ``LinearAero`` (``p̂ = p b/2V``, …).

Parameters not being fitted are held at their current values (their terms are
moved to the left-hand side). Samples past the stall blend (``|α| > 0.9
alpha_stall``) and samples with any invalid signal (or one within the
differentiation window) are left out. The rates are taken as the aerodynamic
rates (the air's rotation is neglected). Ordinary least squares with standard
errors ``s² (XᵀX)⁻¹``: the regressors are measured with noise, so the estimates are
biased (towards zero for noisy regressors) and the standard errors are optimistic;
the method is for starting values of output error, as in Klein & Morelli §5.
"""

import jax
import jax.numpy as jnp
import numpy as np
from scipy.signal import savgol_filter

from ..aircraft import LinearAero
from ._data import _has, _label, _signal, check_inputs
from ._layout import Layout
from ._params import substitute
from ._result import IdentificationResult, result_from

EQUATIONS = {
    "CL": ("CL0", "CL_alpha", "CL_q", "CL_de"),
    "CD": ("CD0", "CD_k"),
    "CY": ("CY_beta", "CY_p", "CY_r", "CY_dr"),
    "Cl": ("Cl_beta", "Cl_p", "Cl_r", "Cl_da", "Cl_dr"),
    "Cm": ("Cm0", "Cm_alpha", "Cm_q", "Cm_de"),
    "Cn": ("Cn_beta", "Cn_p", "Cn_r", "Cn_da", "Cn_dr"),
}
_NEEDS = {
    "CL": ("airspeed", "alpha", "beta", "q", "ax", "az"),
    "CD": ("airspeed", "alpha", "beta", "ax", "az"),
    "CY": ("airspeed", "alpha", "beta", "p", "r", "ay"),
    "Cl": ("airspeed", "alpha", "beta", "p", "q", "r", "ax", "ay", "az"),
    "Cm": ("airspeed", "alpha", "beta", "p", "q", "r", "ax", "ay", "az"),
    "Cn": ("airspeed", "alpha", "beta", "p", "q", "r", "ax", "ay", "az"),
}
REGRESSORS = tuple(n for terms in EQUATIONS.values() for n in terms)
ACCELEROMETERS = ("ax", "ay", "az")
#: What replaces the accelerometers in a log without them (the specific force from states).
_STATES_FOR_FORCE = ("airspeed", "alpha", "beta", "p", "q", "r", "roll", "pitch")
DIFFERENTIATION_WINDOW = 0.2  # s, Savitzky–Golay window for the angular accelerations


def _derivative(x, dt, window):
    return savgol_filter(x, window, 2, deriv=1, delta=dt, mode="interp")


def _log_coefficients(model, log, k, equations, wind):
    """Measured coefficients and regressors of one log (dict of arrays) and the valid mask."""
    aircraft = model.aircraft
    check_inputs(log, k, model)
    needed = sorted({s for e in equations for s in _NEEDS[e]})
    from_states = any(a in needed for a in ACCELEROMETERS) and not all(
        _has(log, a) for a in ACCELEROMETERS
    )
    if from_states:  # no accelerometers: the specific force from the states' derivatives
        needed = sorted((set(needed) - set(ACCELEROMETERS)) | set(_STATES_FOR_FORCE))
    missing = [s for s in needed if not _has(log, s)]
    if not (_has(log, "altitude") or _has(log, "down")):
        missing.append("altitude")
    if missing:
        raise ValueError(
            f"identify (equation error): {_label(log, k)} has no {', '.join(map(repr, missing))}; "
            f"the equations {', '.join(equations)} need {', '.join(needed)} and altitude (or "
            "down). Fit fewer parameters, or use method='output_error'."
        )
    time = np.asarray(log.time, float)
    dt = float(np.median(np.diff(time)))
    window = max(5, int(round(DIFFERENTIATION_WINDOW / dt)) | 1)
    if window > time.size:
        raise ValueError(
            f"identify (equation error): {_label(log, k)} is too short ({time.size} samples) "
            f"for the {window}-sample differentiation window."
        )
    sig, valid = {}, np.ones(time.size, bool)
    for s in needed:
        sig[s], m = _signal(log, s)
        valid &= m
    if _has(log, "altitude"):
        altitude, m = _signal(log, "altitude")
    else:
        down, m = _signal(log, "down")
        altitude = -down
    valid &= m
    for name in ("elevator", "aileron", "rudder", "throttle"):
        if log.has(name):
            sig[name] = np.asarray(log[name], float)
            valid &= np.asarray(log.mask[name], bool)
        else:
            sig[name] = np.zeros(time.size)
    rates = np.stack([sig.get(s, np.zeros(time.size)) for s in ("p", "q", "r")], axis=1)
    if from_states or any(e in ("Cl", "Cm", "Cn") for e in equations):
        # A derivative is only as valid as every sample in its window.
        near_bad = np.convolve((~valid).astype(float), np.ones(window), mode="same") > 0
        valid &= ~near_bad
        omega_dot = np.stack([_derivative(rates[:, j], dt, window) for j in range(3)], axis=1)
    else:
        omega_dot = np.zeros_like(rates)

    v, alpha, beta = sig["airspeed"], sig["alpha"], sig["beta"]
    safe_v = np.where(valid & (v > 0), v, 1.0)
    density = np.asarray(jax.vmap(lambda h: model.atmosphere(h).density)(jnp.asarray(altitude)))
    qs = 0.5 * density * safe_v**2 * float(aircraft.reference_area)
    thrust = np.asarray(
        jax.vmap(lambda th, vv, rho: aircraft.thrust(th, vv, rho))(
            jnp.asarray(sig["throttle"]), jnp.asarray(safe_v), jnp.asarray(density)
        )
    )
    mass = float(aircraft.mass)
    if from_states:
        acc = _specific_force(model, sig, rates, dt, window)
    else:
        acc = np.stack([sig.get(s, np.zeros(time.size)) for s in ACCELEROMETERS], axis=1)
    force_b = mass * acc - np.stack([thrust, 0 * thrust, 0 * thrust], axis=1)  # aerodynamic, N
    c_b = force_b / qs[:, None]
    ca, sa, cb, sb = np.cos(alpha), np.sin(alpha), np.cos(beta), np.sin(beta)
    # Rows of M_ĀB = M_BĀᵀ (DESIGN.md §2): Ā components of a body vector.
    c_xa = ca * cb * c_b[:, 0] + sb * c_b[:, 1] + sa * cb * c_b[:, 2]
    c_ya = -ca * sb * c_b[:, 0] + cb * c_b[:, 1] - sa * sb * c_b[:, 2]
    c_za = -sa * c_b[:, 0] + ca * c_b[:, 2]
    inertia = np.asarray(aircraft.inertia, float)
    h = np.zeros(3)
    if aircraft.propulsion is not None:
        h[0] = float(aircraft.propulsion.angular_momentum)
    moment_cg = omega_dot @ inertia.T + np.cross(rates, rates @ inertia.T + h)
    moment_ref = moment_cg + np.cross(np.asarray(aircraft.cg, float), force_b)
    span, chord = float(aircraft.span), float(aircraft.chord)
    half = 0.5 / safe_v
    cl_meas = -c_za
    out = {
        "CL": cl_meas,
        "CD": -c_xa,
        "CY": c_ya,
        "Cl": moment_ref[:, 0] / (qs * span),
        "Cm": moment_ref[:, 1] / (qs * chord),
        "Cn": moment_ref[:, 2] / (qs * span),
    }
    one = np.ones(time.size)
    p_hat, q_hat, r_hat = (
        rates[:, 0] * span * half,
        rates[:, 1] * chord * half,
        rates[:, 2] * span * half,
    )
    de, da, dr = sig["elevator"], sig["aileron"], sig["rudder"]
    reg = {
        "CL0": one, "CL_alpha": alpha, "CL_q": q_hat, "CL_de": de,
        "CD0": one, "CD_k": cl_meas**2,
        "CY_beta": beta, "CY_p": p_hat, "CY_r": r_hat, "CY_dr": dr,
        "Cl_beta": beta, "Cl_p": p_hat, "Cl_r": r_hat, "Cl_da": da, "Cl_dr": dr,
        "Cm0": one, "Cm_alpha": alpha, "Cm_q": q_hat, "Cm_de": de,
        "Cn_beta": beta, "Cn_p": p_hat, "Cn_r": r_hat, "Cn_da": da, "Cn_dr": dr,
    }  # fmt: skip
    aero = aircraft.aero
    if aero.alpha_stall is not None:
        valid &= np.abs(alpha) < 0.9 * float(aero.alpha_stall)
    valid &= v > 0
    return out, reg, valid, time


def _specific_force(model, sig, rates, dt, window) -> np.ndarray:
    """``a = V̇_B + ω × V_B − g_B`` (m/s², body axes) from airspeed, α, β, the body rates,
    roll and pitch: what accelerometers would read, in calm or steady air."""
    v, alpha, beta = sig["airspeed"], sig["alpha"], sig["beta"]
    v_b = v[:, None] * np.stack(
        [np.cos(alpha) * np.cos(beta), np.sin(beta), np.sin(alpha) * np.cos(beta)], axis=1
    )
    v_dot = np.stack([_derivative(v_b[:, j], dt, window) for j in range(3)], axis=1)
    earth = model.earth
    g = float(jnp.linalg.norm(earth.gravity_o(earth.position_from_n(jnp.zeros(3)))))
    roll, pitch = sig["roll"], sig["pitch"]
    g_b = g * np.stack(
        [-np.sin(pitch), np.sin(roll) * np.cos(pitch), np.cos(roll) * np.cos(pitch)], axis=1
    )
    return v_dot + np.cross(rates, v_b) - g_b


def _check_linear(model) -> None:
    if not isinstance(model.aircraft.aero, LinearAero):
        raise ValueError(
            "identify: the equation-error method needs LinearAero aerodynamics; got "
            f"{type(model.aircraft.aero).__name__} (use method='output_error')."
        )


def regressor_names(model, entries) -> dict[str, str]:
    """The entries (by key) that are ``LinearAero`` coefficients of the regressions, each
    with its coefficient's name: a scalar leaf ``aircraft.aero.<name>`` of a ``LinearAero``."""
    _check_linear(model)
    out = {}
    for e in entries:
        name = e.path.removeprefix("aircraft.aero.")
        if e.path.startswith("aircraft.aero.") and name in REGRESSORS and e.shape == ():
            out[e.key] = name
    return out


def equation_error(model, logs, names, wind=None):
    """Equation-error estimates of the ``LinearAero`` parameters ``names``.

    **Returns:** ``(values, stderr, covariance, noise_std, fits)``: dicts by parameter
    name; the covariance (len(names) square, block diagonal by equation); the residual
    standard deviation of each coefficient equation; per log a dict of ``time``,
    ``measured``, ``predicted``, ``weight`` (n × equations) for the report.
    """
    _check_linear(model)
    bad = [n for n in names if n not in REGRESSORS]
    if bad:
        raise ValueError(
            f"identify: the equation-error method estimates LinearAero coefficients only; "
            f"{', '.join(map(repr, bad))} cannot be estimated by it (use method='output_error')."
        )
    equations = [e for e, terms in EQUATIONS.items() if any(n in terms for n in names)]
    per_log = [_log_coefficients(model, log, k, equations, wind) for k, log in enumerate(logs)]
    aero = model.aircraft.aero
    values, stderr, noise = {}, {}, {}
    cov = np.zeros((len(names), len(names)))
    fitted = {e: [] for e in equations}
    for e in equations:
        free = [n for n in EQUATIONS[e] if n in names]
        fixed = [n for n in EQUATIONS[e] if n not in names]
        ys, xs = [], []
        for out, reg, valid, _ in per_log:
            lhs = out[e] - sum(float(getattr(aero, n)) * reg[n] for n in fixed)
            ys.append(lhs[valid])
            xs.append(np.stack([reg[n][valid] for n in free], axis=1))
        y, x = np.concatenate(ys), np.concatenate(xs)
        if y.size <= len(free):
            raise ValueError(
                f"identify (equation error): too few valid samples ({y.size}) for the {e} "
                f"equation's {len(free)} parameters."
            )
        theta, *_ = np.linalg.lstsq(x, y, rcond=None)
        res = y - x @ theta
        s2 = float(res @ res) / (y.size - len(free))
        c = s2 * np.linalg.pinv(x.T @ x)
        idx = [names.index(n) for n in free]
        cov[np.ix_(idx, idx)] = c
        for i, n in enumerate(free):
            values[n] = float(theta[i])
            stderr[n] = float(np.sqrt(c[i, i]))
        noise[e] = float(np.sqrt(s2))
        for out, reg, valid, _ in per_log:
            model_e = sum(float(getattr(aero, n)) * reg[n] for n in fixed) + sum(
                values[n] * reg[n] for n in free
            )
            fitted[e].append((out[e], model_e, valid))
    fits = []
    for k, (_, _, _, time) in enumerate(per_log):
        fits.append(
            dict(
                time=time,
                measured=np.stack(
                    [np.where(fitted[e][k][2], fitted[e][k][0], 0.0) for e in equations], 1
                ),
                predicted=np.stack([fitted[e][k][1] for e in equations], 1),
                weight=np.stack([fitted[e][k][2].astype(float) for e in equations], 1),
            )
        )
    return values, stderr, cov, noise, fits


def equation_error_result(model, logs, layout: Layout, start, wind) -> IdentificationResult:
    """``identify(..., method="equation_error")``: the regression as an ``IdentificationResult``
    (``start``: θ at the start)."""
    names = regressor_names(model, layout.entries)
    bad = [e.key for e in layout.entries if e.key not in names] + list(layout.extra)
    if bad:
        raise ValueError(
            "identify: the equation-error method estimates LinearAero coefficients only; "
            f"{', '.join(map(repr, bad))} cannot be estimated by it (use method='output_error')."
        )
    keys = [e.key for e in layout.entries]
    values, _, cov, noise, fits = equation_error(model, logs, [names[k] for k in keys], wind)
    theta = np.asarray([values[names[k]] for k in keys], float)
    fitted = substitute(model, layout.entries, [theta[i : i + 1] for i in range(len(keys))])
    sigma = np.asarray(list(noise.values()))
    cost = sum(
        0.5 * float(np.sum((f["weight"] * (f["measured"] - f["predicted"]) / sigma) ** 2))
        for f in fits
    )
    return result_from(
        layout,
        theta,
        cov,
        start,
        fitted,
        wind=wind,
        noise_std=noise,
        cost=cost,
        iterations=1,
        rounds=1,
        success=True,
        method="equation_error",
        signals=tuple(noise),
        fits=fits,
    )
