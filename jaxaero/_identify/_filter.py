r"""Filter error: maximum likelihood through an extended Kalman filter, for logs in turbulence.

Output error (``_output``) assumes that the model, driven by the logged inputs, explains
the whole response and that only the sensors are noisy. In turbulence the aircraft is
also driven by the unmeasured gusts (process noise): the residuals are then the
response to the gusts, large and coloured, the fit chases them and its Cramér–Rao
bounds are far too small. The filter-error method (Maine & Iliff, *Identification of
dynamic systems*, NASA RP-1138 (1985) and RP-1168 (1986); Jategaonkar, *Flight Vehicle
System Identification*, AIAA 2006, ch. 5; Klein & Morelli, *Aircraft System
Identification*, AIAA 2006, ch. 6) fits the parameters to the **innovations** of an
extended Kalman filter run through the model, which corrects the state at every sample
with the measurements and so follows the gust response.

**The filter** (continuous-discrete EKF on the model's own state ``y``, ravelled, and the
across-path gust gradients ``c`` (below); one log, samples ``t_0 … t_{n-1}``):

- Start: ``y_0`` from the first sample, as output error builds it
  (``_residuals.initial_state``), with ``P_0 = J_0 diag(σ_0²) J_0ᵀ``, ``J_0`` the
  Jacobian of the initial state with respect to the nine logged values it is built from
  (airspeed, α, β, p, q, r, roll, pitch, yaw) and ``σ_0`` their measurement noise (the
  signal's σ where it is fitted, else ``INITIAL_STATE_SCALES``).
- Prediction over each sample interval: ``y⁻_k = Φ(y_{k-1})``, the model's vector field
  integrated by ``substeps`` classical Runge–Kutta (RK4) steps with the logged inputs
  (linear between samples), ``P⁻_k = F P_{k-1} Fᵀ + G Q_w Gᵀ`` with
  ``F = exp(A Δt)``, ``A = ∂f/∂y`` at ``y_{k-1}`` (``jax.jacfwd``; a fourth-order Taylor
  series), and ``G = ∂Φ/∂Δw`` (below).
- Update at each sample: ``ν_k = z_k − h(y⁻_k)`` with output error's measurement model
  (the model's ``Outputs`` read by ``_data.column``, through the sensor biases and scale
  factors where fitted; angles wrapped), ``H = ∂h/∂y`` (``jax.jacfwd``),
  ``S_k = H P⁻ Hᵀ + R``, ``K_k = P⁻ Hᵀ S_k⁻¹``, ``y_k = y⁻_k + K_k ν_k``,
  ``P_k = (I − K H) P⁻ (I − K H)ᵀ + K R Kᵀ`` (Joseph form). A masked measurement is
  left out of the update: its row of ``H`` and its innovation are zero, its block of
  ``S`` the identity (contributing nothing to the likelihood).

**The process noise: turbulence.** The unknown is the turbulence intensity σ_t (m/s,
rms per gust component) of an isotropic Dryden field of scale length
``L = turbulence_scale`` (``L_u``, default MIL-HDBK-1797's 533.4 m), frozen and flown
through at the airspeed ``V``. Over one sample interval the gust changes by ``Δw``
(navigation frame), a random walk with the Dryden field's increments for ``Δt ≪ L/V``:
``Var = 2 σ_t² V Δt / L`` along the air-relative path ``ê`` and ``3 σ_t² V Δt / L``
across it (the transverse spectra, of scale ``L/2``, are 1.5 times larger at high
frequency), ``Q_w = σ_t² V Δt / L · (3 I − ê êᵀ)``. The increment enters the model as
the wind field it is, ``GustRamp``: a frozen ramp along the path, zero at the aircraft
at ``t_k`` and ``Δw`` one interval later, so that the model's own wind kinematics give
both its effect on the air-relative state (through ``dV_W/dt``) and the gust rates
that go with it (its half curl: ``q_g = −ẇ/(2V)``, ``r_g = v̇/(2V)`` for a path along
body x, acting through the damping derivatives); ``G = ∂Φ/∂Δw`` by ``jax.jacfwd`` of
the one-interval flight through it. Not modelled: the Dryden filter's slow return to
the mean (time constant ``L/V``, ~10 s; the measurement updates absorb it). Only
``σ_t² / L`` is identified; σ_t is reported for the ``L`` given.

**The across-path gust gradients: an augmented state.** The ramp varies along the path
only, but the model's aerodynamic rates are the body rates less the air's rotation
``½ curl V_W``, whose pitch component ``½ (∂u/∂z − ∂w/∂x)`` (path axes, x = ê, u the
along-path gust) is in isotropic turbulence half the across-path gradient ``∂u/∂z``, of
the same variance as the ramp's ``∂w/∂x`` (both transverse derivatives:
``⟨(∂u₁/∂x₂)²⟩ = 2 ⟨(∂u₁/∂x₁)²⟩`` in any isotropic field); the yaw component likewise
holds ``−½ ∂u/∂y``. The filter carries the rotation of these gradients as three more
states ``c`` (rad/s, navigation frame), entering the model as the wind field they are,
``GradientRotation``: ``V_W = 2 ê ((ê × c)·ρ)``, ρ the position relative to the
aircraft's at ``t_k`` carried with the wind, an along-path gust varying across the path
and zero along it. So it changes neither the wind at the aircraft nor its rate there,
and its half curl ``c − (c·ê) ê`` acts through the damping derivatives (and ``CL_q``,
so in the measurement model too). Held over each interval, ``c`` is a first-order
Gauss–Markov process from sample to sample, ``c_{k+1} = φ c_k + η_k``,
``φ = exp(−V Δt / L)``, ``Cov η_k = (1 − φ²) σ_g² (I − ê êᵀ)`` (the two across-path
components alike, as isotropy has them; none along the path), stationary from the
start (``c_0 = 0``, its block of ``P_0`` ``σ_g² (I − ê êᵀ)``); the transition of the
augmented state is ``[[F, ∂Φ/∂c], [0, φ I]]`` (``∂Φ/∂c`` by ``jax.jacfwd`` with ``G``),
and the gains have three rows for ``c``. Its rms σ_g (of ``½ ∂u/∂z``, rad/s) is
**estimated** with σ_t, not derived from it: the Dryden energy spectrum falls as
``k⁻²``, so its gradients have no finite variance (``∫ k² E(k) dk`` grows with the
smallest eddy; along the path even the spectrum of ``∂u/∂z`` diverges logarithmically):
the gradient an aircraft meets is set by the smallest eddies the air holds, or the
airframe resolves, which (σ_t, L) do not give. The correlation length L is an
assumption (the gradients' own is shorter, the smallest eddies': ~100 m in the
benchmark's field): with it ``c`` is nearly a random walk from sample to sample whose
slow mean the updates correct; on the benchmark's log (seed 0) it fits better than
100 m (Cm_q 0.7 against 1.4 standard errors off; seed 1: both within 1.7). Not
modelled: the rotation about the path ``½ (∂w/∂y − ∂v/∂z)`` (the roll gust ``p_g``; as a
third component of ``c``, driving the unmeasured lateral motion of a longitudinal fit,
it made ``J`` rough in σ_g, jumps of ~1 for 0.2 % in σ_g, and the search for σ_g did
not settle), and the correlation of
``½ ∂u/∂z`` with the ramp's ``−½ ∂w/∂x`` (−¼ at a point in isotropic turbulence). On a
30-s glider log in moderate turbulence (``benchmarks/identify_turbulence.py``, seeds
0–2) every fitted derivative lies within 1.7 standard errors of the truth (Cm_q 0.7 %
high, 0.7 of them, on seed 0; without ``c`` 2.9 % high, 4.6 of them, and up to 6.9
standard errors off on seed 1), where output error's lie up to 15, 29 and 2 off.

**The likelihood** (innovations Gaussian, ``ν_k ~ N(0, S_k)``):

    J(θ, σ_t, σ_g) = ½ Σ_logs Σ_{k ≥ 1} [ν_kᵀ S_k⁻¹ ν_k + ln det S_k],

the EKF a ``jax.lax.scan`` under ``jit`` (``jaxaero._compile``), differentiable in θ, σ_t,
σ_g and the noise (``negative_log_likelihood``). It is minimised in rounds (the relaxation
of Maine & Iliff, RP-1168 ch. 7): the measurement noise ``R = diag σ_j²`` from the measured signals'
second differences (``_output.difference_noise_std``: white noise of σ gives 6σ², the
flight's own curvature is far smaller at flight-log rates; held fixed, which keeps ``R``
from collapsing into process noise, the known ill-conditioning of estimating both);
then per round (1) σ_t, then σ_g, each by a golden-section search of ``J`` at fixed θ
(within a factor e of its current value in the first round, 1.28 later, to 0.1 %), (2) θ by
Levenberg–Marquardt on the whitened innovations ``L_k⁻¹ ν_k(θ)`` (``S_k = L_k L_kᵀ``) with
the gains and ``S_k`` of that round held (Gauss–Newton with the gain's sensitivity
neglected, as RP-1168 does), until θ moves by less than ``THETA_TOL`` standard errors and
σ_t and σ_g by less than ``noise_tol``. The Cramér–Rao bounds are those of that Gauss–Newton
information, ``M = Σ_k (∂ν_k/∂θ)ᵀ S_k⁻¹ (∂ν_k/∂θ)`` (the Fisher information of the
innovations for θ at fixed gains); σ_t's and σ_g's from the curvature of ``J`` in their
logarithms. In calm air σ_t and σ_g go to (near) their floors ``TURBULENCE_RANGE[0]`` and
``GRADIENT_RANGE[0]``, the filter hardly corrects, and the estimates are output error's
within their bounds.

Assumptions: the process noise is the gusts alone (no model error, no other unmeasured
input); the turbulence is isotropic and stationary over the log; the sensors are white
and independent (``R`` diagonal); the EKF's linearisation holds over one sample interval.
"""

import math
import warnings

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jax.flatten_util import ravel_pytree

from .._compile import jit
from ..wind import AbstractWindField
from . import _residuals as rs
from ._data import ANGLES, INITIAL, IdentificationWarning, column
from ._layout import Layout
from ._output import difference_noise_std
from ._params import INITIAL_STATE_SCALES
from ._result import IdentificationResult, result_from
from ._sensors import apply_sensors, by_signal, initial_corrections

#: MIL-HDBK-1797's medium/high-altitude scale length L_u = 1750 ft, m (the default).
DEFAULT_LENGTH_SCALE = 533.4
#: The start value of the turbulence intensity σ_t, m/s (light to moderate turbulence).
START_TURBULENCE = 1.0
#: The range σ_t is searched in, m/s: its floor is where calm air ends up.
TURBULENCE_RANGE = (1e-3, 30.0)
#: The start value of the across-path gust gradient's rms σ_g (of ½ ∂u/∂z), rad/s.
START_GRADIENT = 0.01
#: The range σ_g is searched in, rad/s: its floor is where calm air ends up.
GRADIENT_RANGE = (1e-4, 1.0)
#: The longest RK4 step, s (a sample interval is cut into equal steps no longer).
MAX_STEP = 0.05
#: The θ step has converged when no estimate moves by more than this many standard errors.
THETA_TOL = 0.01
#: σ_t has settled when its step changes ``J`` (a log-likelihood) by less than this.
LIKELIHOOD_TOL = 0.01
#: The half-width of the first round's 1-D searches for ln σ_t and ln σ_g (a factor e) and
#: of the later rounds' (a factor 1.28), around the current value.
SEARCH_WIDTH, REFINE_WIDTH = 1.0, 0.25
#: The width the golden-section searches narrow their bracket to, in ln σ (0.1 %, a tenth
#: of the default ``noise_tol``); each step shrinks it by 0.618.
SEARCH_RESOLUTION = 2e-3


class FilterSetup(eqx.Module):
    """The output-error ``Setup`` (logs, θ's mapping, signals, sensors) and what the filter
    adds: ``length_scale`` L (m) and the RK4 ``substeps`` per sample interval."""

    base: rs.Setup
    length_scale: float = eqx.field(static=True)
    substeps: int = eqx.field(static=True)


class GustRamp(AbstractWindField):
    """A gust increment as a frozen ramp along the air-relative flight path, the filter's
    process noise over one sample interval (module docstring):
    ``V_W(r, t) = Δw · ê·(r − r_k − U (t − t_k)) / (V Δt)``, zero at the aircraft at
    ``t_k``, ``Δw`` there one interval later; its gradient along the path gives the gust
    rates (½ curl) that go with the increment."""

    gust_n: jnp.ndarray
    origin_n: jnp.ndarray
    direction_n: jnp.ndarray
    advection_n: jnp.ndarray
    t0: jnp.ndarray
    length: jnp.ndarray

    def __call__(self, position_n, t):
        along = jnp.dot(
            self.direction_n, position_n - self.origin_n - self.advection_n * (t - self.t0)
        )
        return self.gust_n * (along / self.length)


class GradientRotation(AbstractWindField):
    """The across-path gradient of the along-path gust as a linear wind field, the filter's
    augmented state ``c`` (module docstring): ``V_W(r, t) = 2 ê ((ê × c)·ρ)``,
    ``ρ = r − r_k − U (t − t_k)``: the along-path component ``u`` of the wind varies across
    the path with gradient ``2 ê × c`` (``∂u/∂z = 2 c_y``, ``∂u/∂y = −2 c_z`` in path axes
    x = ê). It is zero along the path (``ρ ∥ ê``), so it changes neither the wind at the
    aircraft nor its rate along the path; its half curl is ``c − (c·ê) ê`` (the component
    of ``c`` along the path is inert)."""

    rotation_n: jnp.ndarray
    origin_n: jnp.ndarray
    direction_n: jnp.ndarray
    advection_n: jnp.ndarray
    t0: jnp.ndarray

    def __call__(self, position_n, t):
        rho = position_n - self.origin_n - self.advection_n * (t - self.t0)
        e = self.direction_n
        return 2.0 * e * jnp.dot(jnp.cross(e, self.rotation_n), rho)


def gradient_covariance(sigma_g, direction_n):
    """The stationary covariance (3, 3) of ``c``: ``σ_g² (I − ê êᵀ)``, the two across-path
    components (pitch and yaw) alike, as isotropy has them; none along the path."""
    eye = jnp.eye(3, dtype=direction_n.dtype)
    return sigma_g**2 * (eye - jnp.outer(direction_n, direction_n))


def _air_path(model, prepared, controls, t, state):
    """The air-relative path at a sample: the model's ``Outputs``, the airspeed V and the
    unit vector ê of the air-relative velocity (local NED)."""
    out = model.outputs(t, state, prepared, controls)
    v_air = out.velocity_o - out.wind_o
    speed = jnp.sqrt(jnp.sum(v_air**2))
    return out, speed, v_air / speed


def substeps_for(setup: rs.Setup, dt0) -> int:
    """RK4 steps per sample interval: the longest interval over ``dt0`` (default
    ``MAX_STEP``), at least one."""
    longest = max(float(np.max(np.diff(np.asarray(d.time, float), axis=1))) for d in setup.groups)
    step = MAX_STEP if dt0 is None else float(dt0)
    return max(1, math.ceil(longest / step - 1e-9))


_RK4_NODES = ((0.0, 0.0, 1.0), (0.5, 0.5, 2.0), (0.5, 0.5, 2.0), (1.0, 1.0, 1.0))


def _rk4(f, t0, t1, y, substeps):
    """``y`` at ``t1``: ``substeps`` classical RK4 steps of ``f(t, y)``, the four stages a
    ``lax.scan`` (the vector field traced once)."""
    h = (t1 - t0) / substeps
    nodes = jnp.asarray(_RK4_NODES, y.dtype)

    def one(t, y):
        def stage(carry, node):
            k, acc = carry
            c, a, b = node[0], node[1], node[2]
            k = f(t + c * h, y + a * h * k)
            return (k, acc + b * k), None

        zero = jnp.zeros_like(y)
        (_, acc), _ = jax.lax.scan(stage, (zero, zero), nodes)
        return y + (h / 6.0) * acc

    return jax.lax.fori_loop(0, substeps, lambda i, y: one(t0 + i * h, y), y)


def _with_value(f):
    """``y -> (f(y), ∂f/∂y)`` by one ``jax.jacfwd``."""

    def both(y):
        v = f(y)
        return v, v

    def g(y):
        jac, v = jax.jacfwd(both, has_aux=True)(y)
        return v, jac

    return g


def measurement(setup: rs.Setup, model, wind, controls, theta, t, state):
    """The predicted measurements (m,) at one sample: output error's measurement model
    (the model's ``Outputs`` read by ``_data.column``, through the fitted sensor biases
    and scale factors, ``_sensors.apply_sensors``)."""
    out = jax.tree.map(lambda a: a[None], model.outputs(t, state, wind, controls))
    h = jnp.stack([column(out, s) for s in setup.signals], axis=1)
    if setup.sensors:
        h = apply_sensors(setup.sensors, setup.signals, theta, jnp.reshape(t, (1,)), h)
    return h[0]


def _wrap(d):
    return jnp.arctan2(jnp.sin(d), jnp.cos(d))


def _transition(a, dt):
    """``exp(A Δt)`` by its Taylor series to fourth order (‖A Δt‖ < 1 between samples)."""
    adt = a * dt
    term = jnp.eye(a.shape[0], dtype=a.dtype)
    out = term
    for k in range(1, 5):
        term = term @ adt / k
        out = out + term
    return out


def filter_log(fs: FilterSetup, model, wind, theta, turbulence, gradient, sigma, data, offsets):
    """The EKF through one log (module docstring) with turbulence intensity σ_t
    (``turbulence``) and across-path gradient rms σ_g (``gradient``): innovations ν
    (n−1, m), their covariances S (n−1, m, m), the gains K (n−1, n_state + 3, m; the last
    three rows the gradient state's) and the one-step predictions of the measurements
    (n, m; the first at ``y_0``)."""
    setup = fs.base
    signals = setup.signals
    dtype = theta.dtype
    prepared = wind.prepared()
    controls = data.schedule
    is_angle = jnp.asarray([s in ANGLES for s in signals])
    y0_flat, unravel = ravel_pytree(rs.initial_state(model, wind, data, offsets))
    n_state = y0_flat.shape[0]

    def start(o):
        return ravel_pytree(rs.initial_state(model, wind, data, offsets + o))[0]

    j0 = jax.jacfwd(start)(jnp.zeros(len(INITIAL), dtype))
    s0 = jnp.stack(
        [
            sigma[signals.index(s)] if s in signals else jnp.asarray(INITIAL_STATE_SCALES[s], dtype)
            for s in INITIAL
        ]
    )
    # The augmented state (y, c), c the across-path gradients' rotation, zero at the start
    # with its stationary covariance.
    _, _, along0 = _air_path(model, prepared, controls, data.time[0], unravel(y0_flat))
    p0 = jax.scipy.linalg.block_diag((j0 * s0**2) @ j0.T, gradient_covariance(gradient, along0))
    x0 = jnp.concatenate([y0_flat, jnp.zeros(3, dtype)])

    def field(w):
        return lambda t, y: ravel_pytree(model.vector_field(t, unravel(y), w, controls))[0]

    eye = jnp.eye(n_state + 3, dtype=dtype)
    eye3 = jnp.eye(3, dtype=dtype)
    r_diag = sigma**2

    def step(carry, xs):
        xa, p = carry
        y, c = xa[:n_state], xa[n_state:]
        t0, t1, z, w = xs
        dt = t1 - t0
        out, speed, along = _air_path(model, prepared, controls, t0, unravel(y))

        def rotation(c):
            return GradientRotation(c, out.position_n, along, out.wind_o, t0)

        def flow(u):  # u = (Δw, c): the gust increment and the gradient state
            ramp = GustRamp(u[:3], out.position_n, along, out.wind_o, t0, speed * dt)
            return _rk4(field(prepared + ramp + rotation(u[3:])), t0, t1, y, fs.substeps)

        y_pred, g = _with_value(flow)(jnp.concatenate([jnp.zeros(3, dtype), c]))
        _, a = _with_value(lambda y: field(prepared + rotation(c))(t0, y))(y)
        # c: first-order Gauss–Markov, correlation time L / V.
        decay = jnp.exp(-speed * dt / fs.length_scale)
        tr = jnp.block(
            [[_transition(a, dt), g[:, 3:]], [jnp.zeros((3, n_state), dtype), decay * eye3]]
        )
        g_w = jnp.concatenate([g[:, :3], jnp.zeros((3, 3), dtype)])
        # Dryden increments: 2 σ² V Δt / L along the path, 3 σ² V Δt / L across it.
        q_w = turbulence**2 * speed * dt / fs.length_scale * (3.0 * eye3 - jnp.outer(along, along))
        q_c = (1.0 - decay**2) * gradient_covariance(gradient, along)
        p_pred = tr @ p @ tr.T + g_w @ q_w @ g_w.T
        p_pred = p_pred.at[n_state:, n_state:].add(q_c)
        x_pred = jnp.concatenate([y_pred, decay * c])

        def measure(xa):
            wind_1 = prepared + rotation(xa[n_state:])
            return measurement(setup, model, wind_1, controls, theta, t1, unravel(xa[:n_state]))

        h, hj = _with_value(measure)(x_pred)
        valid = w > 0
        nu = jnp.where(is_angle, _wrap(z - h), z - h)
        nu = jnp.where(valid, nu, 0.0)
        hm = jnp.where(valid[:, None], hj, 0.0)
        s = hm @ p_pred @ hm.T + jnp.diag(jnp.where(valid, r_diag, 1.0))
        s = 0.5 * (s + s.T)
        k = jnp.linalg.solve(s, hm @ p_pred).T
        x_new = x_pred + k @ nu
        a = eye - k @ hm
        p_new = a @ p_pred @ a.T + (k * jnp.where(valid, r_diag, 0.0)) @ k.T
        p_new = 0.5 * (p_new + p_new.T)
        return (x_new, p_new), (nu, s, h, k)

    xs = (data.time[:-1], data.time[1:], data.measured[1:], data.weight[1:])
    _, (nus, ss, hs, ks) = jax.lax.scan(step, (x0, p0), xs)
    h0 = measurement(setup, model, prepared, controls, theta, data.time[0], unravel(y0_flat))
    return nus, ss, ks, jnp.concatenate([h0[None], hs])


def fixed_gain_log(fs: FilterSetup, model, wind, theta, data, offsets, gains):
    """The filter through one log with the gains ``gains`` (n−1, n_state + 3, m) held: the
    innovations (n−1, m) as functions of θ alone (the augmented state ``(y, c)``
    propagated through the model, ``c`` through its Gauss–Markov decay, and corrected by
    ``K_k ν_k``; no covariance), for the Gauss–Newton step on θ."""
    setup = fs.base
    prepared = wind.prepared()
    controls = data.schedule
    is_angle = jnp.asarray([s in ANGLES for s in setup.signals])
    y0_flat, unravel = ravel_pytree(rs.initial_state(model, wind, data, offsets))
    n_state = y0_flat.shape[0]

    def step(xa, xs):
        t0, t1, z, w, k = xs
        y, c = xa[:n_state], xa[n_state:]
        out, speed, along = _air_path(model, prepared, controls, t0, unravel(y))
        wind_k = prepared + GradientRotation(c, out.position_n, along, out.wind_o, t0)

        def f(t, y):
            return ravel_pytree(model.vector_field(t, unravel(y), wind_k, controls))[0]

        y = _rk4(f, t0, t1, y, fs.substeps)
        c = jnp.exp(-speed * (t1 - t0) / fs.length_scale) * c
        wind_1 = prepared + GradientRotation(c, out.position_n, along, out.wind_o, t0)
        pred = measurement(setup, model, wind_1, controls, theta, t1, unravel(y))
        nu = jnp.where(is_angle, _wrap(z - pred), z - pred)
        nu = jnp.where(w > 0, nu, 0.0)
        return jnp.concatenate([y, c]) + k @ nu, nu

    x0 = jnp.concatenate([y0_flat, jnp.zeros(3, y0_flat.dtype)])
    xs = (data.time[:-1], data.time[1:], data.measured[1:], data.weight[1:], gains)
    return jax.lax.scan(step, x0, xs)[1]


def _per_group(setup: rs.Setup, theta, offsets, fn, *extra):
    """``fn(data, offsets, *extra_per_log)`` for every log, batched per group (no ``vmap``
    for a group of one); returns per group a tuple of outputs with a leading log axis."""
    out = []
    for g, (data, logs) in enumerate(zip(setup.groups, setup.group_logs, strict=True)):
        o = offsets[jnp.asarray(logs)]
        if setup.initial_sensors:
            o = o + initial_corrections(setup.initial_sensors, theta, data.initial)
        args = [e[g] for e in extra]
        if len(logs) == 1:
            one = fn(jax.tree.map(lambda a: a[0], data), o[0], *(a[0] for a in args))
            out.append(jax.tree.map(lambda a: a[None], one))
        else:
            out.append(jax.vmap(fn)(data, o, *args))
    return out


def _theta(setup: rs.Setup, x):
    return setup.theta_start + setup.scale * x


def _likelihood(nu, s):
    """``½ Σ_k [ν_kᵀ S_k⁻¹ ν_k + ln det S_k]`` and the Cholesky factors of the ``S_k``."""
    chol = jnp.linalg.cholesky(s)
    white = jax.scipy.linalg.solve_triangular(chol, nu[..., None], lower=True)[..., 0]
    logdet = 2.0 * jnp.sum(jnp.log(jnp.diagonal(chol, axis1=-2, axis2=-1)))
    return 0.5 * (jnp.sum(white**2) + logdet), chol


def innovations(fs: FilterSetup, x, log_process, log_sigma):
    """The EKF through every log at ``θ = θ_start + scale · x``, ``(σ_t, σ_g) =
    exp(log_process)``, σ = exp(log_sigma): innovations (N, m) and covariances (N, m, m) of
    all logs concatenated; per group the gains and the predictions."""
    setup = fs.base
    theta = _theta(setup, x)
    model, wind, offsets = rs.parameters(setup, theta)
    (turbulence, gradient), sigma = jnp.exp(log_process), jnp.exp(log_sigma)

    def one(d, o):
        return filter_log(fs, model, wind, theta, turbulence, gradient, sigma, d, o)

    out = _per_group(setup, theta, offsets, one)
    m = len(setup.signals)
    nu = jnp.concatenate([o[0].reshape(-1, m) for o in out])
    s = jnp.concatenate([o[1].reshape(-1, m, m) for o in out])
    return nu, s, tuple(o[2] for o in out), tuple(o[3] for o in out)


def negative_log_likelihood(fs: FilterSetup, phi):
    """The filter-error cost ``J(φ)``, ``φ = (x, ln σ_t, ln σ_g, ln σ_1 … ln σ_m)`` (the
    constant ``½ N m ln 2π`` left out): differentiable in every element of φ."""
    n = fs.base.theta_start.shape[0]
    nu, s, _, _ = innovations(fs, phi[:n], phi[n : n + 2], phi[n + 2 :])
    return _likelihood(nu, s)[0]


@jit
def cost(phi, fs: FilterSetup):
    """``negative_log_likelihood``, compiled."""
    return negative_log_likelihood(fs, phi)


@jit
def run_filter(x, log_process, log_sigma, fs: FilterSetup):
    """The EKF at fixed parameters and noise (``log_process = (ln σ_t, ln σ_g)``): ``J``,
    the Cholesky factors of the ``S_k``, and per group the gains and the predictions."""
    nu, s, gains, preds = innovations(fs, x, log_process, log_sigma)
    value, chol = _likelihood(nu, s)
    return value, chol, gains, preds


def fixed_gain_residuals(x, fs: FilterSetup, gains, chol):
    """The whitened innovations ``L_k⁻¹ ν_k(θ)`` of all logs (N·m,) with the gains and the
    innovation covariances (``chol``: their Cholesky factors) held: the least-squares
    problem of the θ step."""
    setup = fs.base
    theta = _theta(setup, x)
    model, wind, offsets = rs.parameters(setup, theta)

    def one(d, o, k):
        return fixed_gain_log(fs, model, wind, theta, d, o, k)

    out = _per_group(setup, theta, offsets, one, gains)
    nu = jnp.concatenate([o.reshape(-1, o.shape[-1]) for o in out])
    white = jax.scipy.linalg.solve_triangular(chol, nu[..., None], lower=True)[..., 0]
    return jnp.where(jnp.isfinite(white), white, rs.FAILED).reshape(-1)


@jit
def residuals_and_jacobian(x, fs: FilterSetup, gains, chol):
    """``fixed_gain_residuals`` and their Jacobian in x (one forward-mode pass)."""

    def both(x):
        r = fixed_gain_residuals(x, fs, gains, chol)
        return r, r

    j, r = jax.jacfwd(both, has_aux=True)(x)
    return r, j


def _theta_step(fs: FilterSetup, x, gains, chol, max_steps: int):
    """Levenberg–Marquardt on ``½‖r(x)‖²`` (``fixed_gain_residuals``) from ``x``: the
    estimate, whether it converged (no element moved by ``THETA_TOL`` standard errors),
    the steps taken, and the Jacobian at the estimate."""
    dtype = fs.base.theta_start.dtype

    def evaluate(x):
        r, j = residuals_and_jacobian(jnp.asarray(x, dtype), fs, gains, chol)
        r, j = np.asarray(r, float), np.asarray(j, float)
        return 0.5 * float(r @ r), r, np.where(np.isfinite(j), j, 0.0)

    value, r, j = evaluate(x)
    damping, steps = 1e-3, 0
    for _ in range(max_steps):
        m, g = j.T @ j, j.T @ r
        diag = np.where(np.diag(m) > 0, np.diag(m), 1.0)
        accepted = False
        while damping < 1e12:
            delta = -np.linalg.solve(m + damping * np.diag(diag), g)
            t_value, t_r, t_j = evaluate(x + delta)
            if np.isfinite(t_value) and t_value <= value:
                break_now = np.all(np.abs(delta) <= THETA_TOL * np.sqrt(np.diag(np.linalg.pinv(m))))
                x, value, r, j = x + delta, t_value, t_r, t_j
                damping, accepted = max(damping / 10.0, 1e-9), True
                break
            damping *= 10.0
        steps += 1
        if not accepted:
            return x, False, steps, j
        if break_now:
            return x, True, steps, j
    return x, False, steps, j


def _golden(fn, low: float, high: float, steps: int) -> float:
    """The minimiser of ``fn`` on ``[low, high]`` by golden-section search."""
    ratio = (math.sqrt(5.0) - 1.0) / 2.0
    a, b = low, high
    c, d = b - ratio * (b - a), a + ratio * (b - a)
    fc, fd = fn(c), fn(d)
    for _ in range(steps):
        if fc <= fd:
            b, d, fd = d, c, fc
            c = b - ratio * (b - a)
            fc = fn(c)
        else:
            a, c, fc = c, d, fd
            d = a + ratio * (b - a)
            fd = fn(d)
    return c if fc <= fd else d


def _process_step(fs: FilterSetup, x, log_process, which: int, log_sigma, width: float):
    """At fixed θ, measurement noise and the other process-noise parameter: the ML
    ``log_process[which]`` (0: ln σ_t, 1: ln σ_g) by golden-section searches of ``J``
    within ``± width`` of the current value (to ``SEARCH_RESOLUTION``), moved on by
    ``± SEARCH_WIDTH`` while the minimum is at the edge of the bracket (within
    ``TURBULENCE_RANGE`` or ``GRADIENT_RANGE``); the floor itself where that is better
    (calm air). Returns ``log_process`` with it and how much ``J`` decreased."""
    dtype = fs.base.theta_start.dtype
    xj, sig = jnp.asarray(x, dtype), jnp.asarray(log_sigma, dtype)
    log_process = np.asarray(log_process, float)

    def at(value):
        out = log_process.copy()
        out[which] = value
        return out

    def j_of(lt):
        value = float(run_filter(xj, jnp.asarray(at(lt), dtype), sig, fs)[0])
        return value if np.isfinite(value) else np.inf

    low, high = (math.log(b) for b in (TURBULENCE_RANGE, GRADIENT_RANGE)[which])
    found = float(log_process[which])
    for _ in range(6):  # a minimum at the bracket's edge: search on beyond it, wider
        a, b = max(low, found - width), min(high, found + width)
        steps = math.ceil(math.log(2.0 * width / SEARCH_RESOLUTION) / math.log(1.618034))
        found = _golden(j_of, a, b, steps)
        edge = 0.05 * width
        if not ((found <= a + edge and a > low) or (found >= b - edge and b < high)):
            break
        width = SEARCH_WIDTH
    if found <= low + 0.05 and j_of(low) <= j_of(found):
        found = low
    return at(found), j_of(float(log_process[which])) - j_of(found)


def filter_error(
    fs: FilterSetup,
    layout: Layout,
    start,
    *,
    max_iterations: int,
    noise_rounds: int,
    noise_tol: float,
    labels=None,
) -> IdentificationResult:
    """The filter-error fit (module docstring) from ``fs``'s start values, the measurement
    noise from the signals' second differences: rounds of a turbulence step (σ_t by a 1-D
    search of the likelihood at fixed θ) and a θ step (Levenberg–Marquardt on the
    fixed-gain whitened innovations, at most ``max_iterations`` steps), at most
    ``noise_rounds`` rounds, until θ takes at most one step, within ``THETA_TOL`` standard
    errors, and σ_t changes by less than ``noise_tol`` (or ``J`` by less than
    ``LIKELIHOOD_TOL``); ``labels``: the logs' names."""
    setup = fs.base
    if labels is None:
        labels = [f"log {k}" for k in range(sum(len(ks) for ks in setup.group_logs))]
    dtype = setup.theta_start.dtype
    n = setup.theta_start.shape[0]
    log_sigma = np.log(difference_noise_std(setup))
    log_process = np.log([START_TURBULENCE, START_GRADIENT])
    x = np.zeros(n)
    iterations, rounds, converged = 0, 0, False
    for rounds in range(1, noise_rounds + 1):  # noqa: B007 (reported after the loop)
        settled = True
        for which in (0, 1):  # σ_t, then σ_g
            before = log_process[which]
            width = SEARCH_WIDTH if rounds == 1 else REFINE_WIDTH
            log_process, gained = _process_step(fs, x, log_process, which, log_sigma, width)
            # Settled when it moved by less than noise_tol, or moved the likelihood by
            # less than LIKELIHOOD_TOL (calm air: J is flat in σ near 0).
            changed = abs(math.exp(log_process[which] - before) - 1.0)
            settled = settled and (changed < noise_tol or gained < LIKELIHOOD_TOL)
        _, chol, gains, _ = run_filter(
            jnp.asarray(x, dtype),
            jnp.asarray(log_process, dtype),
            jnp.asarray(log_sigma, dtype),
            fs,
        )
        x, ok, steps, _ = _theta_step(fs, x, gains, chol, max_iterations)
        iterations += steps
        if ok and steps <= 1 and settled:
            converged = True
            break
    # The likelihood, gains and predictions at the estimate, and the Jacobian there.
    value, chol, gains, preds = run_filter(
        jnp.asarray(x, dtype), jnp.asarray(log_process, dtype), jnp.asarray(log_sigma, dtype), fs
    )
    value = float(value)
    _, j = residuals_and_jacobian(jnp.asarray(x, dtype), fs, gains, chol)
    j = np.asarray(j, float)
    j = np.where(np.isfinite(j), j, 0.0)
    scale = np.asarray(setup.scale, float)
    j_theta = j / scale[None, :]
    cov = np.linalg.pinv(j_theta.T @ j_theta)
    blind = ~np.any(j_theta != 0.0, axis=0)
    cov[blind, blind] = np.inf
    theta = np.asarray(setup.theta_start, float) + scale * x
    turbulence, gradient = (math.exp(v) for v in log_process)
    turbulence_stderr, gradient_stderr = (
        _process_stderr(fs, x, log_process, which, log_sigma, value) for which in (0, 1)
    )
    sigma = np.exp(log_sigma)
    fitted_model, fitted_wind, _ = rs.parameters(setup, jnp.asarray(theta, dtype))

    fits, messages = {}, []
    for d, pred, ks in zip(setup.groups, preds, setup.group_logs, strict=True):
        for i, k in enumerate(ks):
            p = np.asarray(pred[i], float)
            fits[k] = dict(
                time=np.asarray(d.time[i], float),
                measured=np.asarray(d.measured[i], float),
                predicted=p,
                weight=np.asarray(d.weight[i], float),
            )
            bad = ~np.all(np.isfinite(p), axis=1)
            if bad.any():
                messages.append(
                    f"{labels[k]}: the filter's prediction is not finite from t = "
                    f"{float(d.time[i][np.argmax(bad)]):.4g} s (the model left its valid range "
                    "between two samples); start nearer (initial=...) or cut the log there "
                    "(log.slice(t0, t1))"
                )
    for message in messages:
        warnings.warn(f"identify: {message}", IdentificationWarning, stacklevel=3)
    converged = converged and np.all(np.isfinite(theta)) and not messages
    if not converged and not messages:
        warnings.warn(
            f"identify: the filter-error fit did not converge ({iterations} solver steps in "
            f"{rounds} rounds of noise and θ steps, at most max_iterations = {max_iterations} "
            f"each, noise_rounds = {noise_rounds}); the values are where the solver stopped: "
            "start nearer (initial=..., e.g. an output-error fit's values) or allow more steps "
            "(max_iterations=...).",
            IdentificationWarning,
            stacklevel=3,
        )
    return result_from(
        layout,
        theta,
        cov,
        start,
        fitted_model,
        wind=fitted_wind,
        noise_std=dict(zip(setup.signals, sigma.tolist(), strict=True)),
        sensor_errors=by_signal(
            [n if i in {p[2] for p in setup.sensors} else "" for i, n in enumerate(layout.names)],
            theta,
        ),
        diagnostics=tuple(messages),
        cost=value,
        iterations=iterations,
        rounds=rounds,
        success=bool(converged),
        method="filter_error",
        signals=setup.signals,
        fits=[fits[k] for k in sorted(fits)],
        turbulence_sigma=turbulence,
        turbulence_stderr=turbulence_stderr,
        turbulence_length_scale=float(fs.length_scale),
        turbulence_gradient_sigma=gradient,
        turbulence_gradient_stderr=gradient_stderr,
    )


def _process_stderr(fs: FilterSetup, x, log_process, which: int, log_sigma, value) -> float:
    """The standard error of σ_t (``which`` 0) or σ_g (1) from the curvature of ``J`` in its
    logarithm at the other's estimate (central differences, step 0.05: the observed
    information), ``inf`` at the floor (calm air: no bound)."""
    if log_process[which] <= math.log((TURBULENCE_RANGE, GRADIENT_RANGE)[which][0]) + 1e-9:
        return math.inf
    dtype = fs.base.theta_start.dtype
    h = 0.05
    values = [
        float(
            run_filter(
                jnp.asarray(x, dtype),
                jnp.asarray(np.asarray(log_process) + d * np.eye(2)[which], dtype),
                jnp.asarray(log_sigma, dtype),
                fs,
            )[0]
        )
        for d in (-h, h)
    ]
    curvature = (values[0] - 2.0 * value + values[1]) / h**2
    return math.exp(log_process[which]) / math.sqrt(curvature) if curvature > 0 else math.inf
