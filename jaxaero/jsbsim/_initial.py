"""JSBSim initial conditions (``ic/`` properties or an initialisation file) as the keywords
of ``AbstractModel.initial_state``."""

from __future__ import annotations

import math
import os
from pathlib import Path

import jax.numpy as jnp

from .._frames import dcm_from_quat_normalized, matvec3, quat_from_euler
from ..atmosphere import P_SEA_LEVEL, T_SEA_LEVEL
from ..atmosphere._atmosphere import GAMMA, R_AIR
from ._auxiliary import mach_from_impact_pressure, pitot_total_pressure
from ._xml import convert, fail, number, read_xml

FT = 0.3048
KT_FPS = 1.6878098571  # JSBSim's kts -> ft/s
_SPEED_OF_SOUND_SL = math.sqrt(GAMMA * R_AIR * T_SEA_LEVEL)  # m/s, the standard day's
DEG = math.pi / 180.0

#: Elements of a version-1 JSBSim initialisation file -> (ic/ property, JSBSim unit).
_RESET = {
    "ubody": ("ic/u-fps", "FT/SEC"),
    "vbody": ("ic/v-fps", "FT/SEC"),
    "wbody": ("ic/w-fps", "FT/SEC"),
    "longitude": ("ic/long-gc-rad", "RAD"),
    "altitude": ("ic/h-sl-ft", "FT"),
    "altitudeMSL": ("ic/h-sl-ft", "FT"),
    "phi": ("ic/phi-rad", "RAD"),
    "theta": ("ic/theta-rad", "RAD"),
    "psi": ("ic/psi-true-rad", "RAD"),
    "alpha": ("ic/alpha-rad", "RAD"),
    "beta": ("ic/beta-rad", "RAD"),
    "gamma": ("ic/gamma-rad", "RAD"),
    "vt": ("ic/vt-fps", "FT/SEC"),
    "vc": ("ic/vc-kts", "KTS"),
    "mach": ("ic/mach", ""),
}
_SPEED = {"FT/SEC": 1.0, "FT/S": 1.0, "KTS": KT_FPS, "M/S": 3.2808399, "M/SEC": 3.2808399}
SUPPORTED_IC = (
    "ic/h-sl-ft",
    "ic/geod-alt-ft",
    "ic/lat-geod-deg",
    "ic/lat-geod-rad",
    "ic/long-gc-deg",
    "ic/long-gc-rad",
    "ic/vt-fps",
    "ic/vt-kts",
    "ic/vc-kts",
    "ic/mach",
    "ic/u-fps",
    "ic/v-fps",
    "ic/w-fps",
    "ic/alpha-deg",
    "ic/alpha-rad",
    "ic/beta-deg",
    "ic/beta-rad",
    "ic/theta-deg",
    "ic/theta-rad",
    "ic/phi-deg",
    "ic/phi-rad",
    "ic/psi-true-deg",
    "ic/psi-true-rad",
    "ic/gamma-deg",
    "ic/gamma-rad",
    "ic/p-rad_sec",
    "ic/q-rad_sec",
    "ic/r-rad_sec",
)


def read_reset(path) -> dict:
    """The ``ic/`` properties of a JSBSim initialisation file (version 1 elements
    ``ubody, vbody, wbody, latitude, longitude, altitude, phi, theta, psi, alpha, beta,
    gamma, vt, vc, mach``; every other element is refused with its line)."""
    root = read_xml(path, "JSBSim initialisation file")
    file = os.fspath(path)
    if root.tag != "initialize":
        raise fail(root, f"{file!r} is not a JSBSim initialisation file (<initialize>).")
    if root.attrib.get("version", "1") not in ("1", "1.0"):
        raise fail(root, "only version 1 initialisation files are supported yet.")
    out = {}
    for child in root.children:
        value = number(child)
        if child.tag == "latitude":
            kind = child.attrib.get("type", "")
            if kind not in ("geod", "geodetic") and value != 0.0:
                raise fail(
                    child, 'a geocentric latitude is not supported yet; write type="geodetic".'
                )
            out["ic/lat-geod-rad"] = convert(value, child, "RAD")
        elif child.tag in _RESET:
            name, unit = _RESET[child.tag]
            if unit in ("FT/SEC", "KTS"):
                given = child.attrib.get("unit", unit).upper()
                if given not in _SPEED:
                    raise fail(child, f"unit={given!r}: expected one of {sorted(_SPEED)}.")
                value = value * _SPEED[given] / _SPEED[unit]
            elif unit:
                value = convert(value, child, unit)
            out[name] = value
        else:
            raise fail(child, f"<{child.tag}> is not supported yet in an initialisation file.")
    return out


def _get(ic: dict, base: str, default=None):
    """``ic/<base>-deg`` or ``-rad`` (or the exact name), in rad / its unit."""
    for suffix, scale in (("-rad", 1.0), ("-deg", DEG), ("", 1.0)):
        if base + suffix in ic:
            return jnp.asarray(ic[base + suffix], float) * scale
    return default


def _true_airspeed_from_calibrated(model, vc_kts, altitude):
    """True airspeed (m/s) of a calibrated one at the model's atmosphere, as
    ``FGAuxiliary::MachFromVcalibrated``: the impact pressure that ``vc`` gives on the
    standard day at sea level (U.S. 1976, in SI; Rayleigh's pitot formula above Mach 1),
    then the Mach number with that impact pressure at the local static pressure."""
    air = model.atmosphere(altitude)
    mach_sl = vc_kts * KT_FPS * FT / _SPEED_OF_SOUND_SL
    qc = pitot_total_pressure(mach_sl, P_SEA_LEVEL) - P_SEA_LEVEL
    return mach_from_impact_pressure(qc, air.pressure) * air.speed_of_sound


def initial_keywords(model, ic) -> dict:
    """``initial_state`` keywords for ``ic`` (a dict of ``ic/`` properties or a file)."""
    if isinstance(ic, (str, os.PathLike, Path)):
        ic = read_reset(ic)
    if not isinstance(ic, dict):
        raise ValueError(f"initial_state_from_jsbsim: give a dict or a file; got {type(ic)}.")
    unknown = sorted(set(ic) - set(SUPPORTED_IC))
    if unknown:
        raise ValueError(
            f"initial_state_from_jsbsim: {', '.join(map(repr, unknown))} not supported; "
            f"supported: {', '.join(SUPPORTED_IC)}."
        )
    if "ic/geod-alt-ft" in ic and "ic/h-sl-ft" in ic:
        raise ValueError("initial_state_from_jsbsim: give ic/geod-alt-ft or ic/h-sl-ft.")
    altitude = FT * jnp.asarray(ic.get("ic/geod-alt-ft", ic.get("ic/h-sl-ft", 0.0)), float)
    out = {"altitude": altitude}
    lat, lon = _get(ic, "ic/lat-geod"), _get(ic, "ic/long-gc")
    if lat is not None:
        out["latitude"] = lat
    if lon is not None:
        out["longitude"] = lon
    alpha, beta = _get(ic, "ic/alpha", jnp.zeros(())), _get(ic, "ic/beta", jnp.zeros(()))
    phi, psi = _get(ic, "ic/phi", jnp.zeros(())), _get(ic, "ic/psi-true", jnp.zeros(()))
    theta, gamma = _get(ic, "ic/theta"), _get(ic, "ic/gamma")
    if theta is not None and gamma is not None:
        raise ValueError("initial_state_from_jsbsim: give ic/theta or ic/gamma, not both.")
    if gamma is not None:
        if float(phi) != 0.0 or float(beta) != 0.0:
            raise ValueError(
                "initial_state_from_jsbsim: ic/gamma is supported with phi = beta = 0 only "
                "(then theta = alpha + gamma); give ic/theta instead."
            )
        theta = alpha + gamma
    theta = jnp.zeros(()) if theta is None else theta
    out["euler"] = jnp.stack([psi, theta, phi])
    body = [k for k in ("ic/u-fps", "ic/v-fps", "ic/w-fps") if k in ic]
    speeds = [k for k in ("ic/vt-fps", "ic/vt-kts", "ic/vc-kts", "ic/mach") if k in ic]
    if body and (speeds or "ic/alpha-rad" in ic or "ic/alpha-deg" in ic):
        raise ValueError(
            "initial_state_from_jsbsim: give body velocities ic/u-fps, v-fps, w-fps or an "
            "airspeed with alpha and beta, not both."
        )
    if len(speeds) > 1:
        raise ValueError(f"initial_state_from_jsbsim: give one of {', '.join(speeds)}.")
    if body:
        uvw = (
            jnp.stack(
                [jnp.asarray(ic.get(k, 0.0), float) for k in ("ic/u-fps", "ic/v-fps", "ic/w-fps")]
            )
            * FT
        )
        out["velocity_o"] = matvec3(dcm_from_quat_normalized(quat_from_euler(psi, theta, phi)), uvw)
    else:
        if "ic/vt-fps" in ic:
            speed = FT * jnp.asarray(ic["ic/vt-fps"], float)
        elif "ic/vt-kts" in ic:
            speed = FT * KT_FPS * jnp.asarray(ic["ic/vt-kts"], float)
        elif "ic/vc-kts" in ic:
            speed = _true_airspeed_from_calibrated(model, jnp.asarray(ic["ic/vc-kts"]), altitude)
        elif "ic/mach" in ic:
            speed = jnp.asarray(ic["ic/mach"], float) * model.atmosphere(altitude).speed_of_sound
        else:
            raise ValueError("initial_state_from_jsbsim: give a speed (ic/vt-fps, ...).")
        out.update(airspeed=speed, alpha=alpha, beta=beta)
    rates = [jnp.asarray(ic.get(f"ic/{c}-rad_sec", 0.0), float) for c in "pqr"]
    out["body_rates"] = jnp.stack(rates)
    out["rates"] = "earth"
    return out
