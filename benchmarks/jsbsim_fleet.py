#!/usr/bin/env python
"""Issue 15's fleet check: every aircraft shipped with the ``jsbsim`` package that
``ja.jsbsim.load`` accepts, compiled and flown 1 s beside JSBSim itself.

Per aircraft: ``load`` as it is (the c172x and f16 with the systems named in
``tests/jsbsim_flight_case.py`` left out; an aircraft whose engines are refused, without
them), then one flight condition for all: 5 000 ft, the true airspeed at which its
weight needs C_L = 0.5 (JSBSim's weight and wing area), wings level, no trim, controls at
JSBSim's start (engines running at that throttle if it has any). JSBSim flies 1 s at
120 and at 1 200 Hz; jaxaero flies the same second from JSBSim's start (its flight state,
engine states and FCS states: without a trim JSBSim's filters and kinematics start from
0, not at rest, ``tests/jsbsim_flight_case.start_state``). Printed: whether
it loaded (else the reason, one line), the compile-and-run time, and per signal the
largest ratio of jaxaero's error (against JSBSim's 1 200 Hz flight) to JSBSim's own
120-vs-1 200 Hz difference; "PASS" where every signal is within ``K |120 − 1 200| +
floor`` (the bound of ``benchmarks/jsbsim_flights.py``). A JSBSim that cannot fly the
condition (e.g. run_ic fails) is reported, not counted against jaxaero. Nor is one
whose own flight does not converge as its rate rises: JSBSim also flies at 4 800 Hz, and
where some signal's |1 200 − 4 800 Hz| exceeds a quarter of its |120 − 4 800 Hz| (plus the
floor; a first-order integrator's is about a thirteenth) the status is "JSBSim unconverged" and
the 1 200-Hz flight is no reference (the paraglider: JSBSim's α̇, from the previous
frame's accelerations, feeds its C_L_α̇ lift back with a gain above 1 per frame, so its
α̇ alternates in sign and grows; ``benchmarks/README.md``). About 20 s per aircraft
(compilation).

    python benchmarks/jsbsim_fleet.py [--aircraft c172x SGS ...] [--k 1]
"""

import argparse
import sys
import time
from pathlib import Path

import _harness as h
import numpy as np

import jaxaero as ja

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
import jsbsim_flight_case as fl  # noqa: E402

FT = fl.FT
#: ``load`` options of the aircraft that load only with systems left out.
OPTIONS = {name: case.load for name, case in fl.CASES.items() if case.load}
ALTITUDE_FT = 5000.0
RHO_5000FT = 0.0020482  # slug/ft³, US 1976 at 5 000 ft
LIFT_COEFFICIENT = 0.5


def shipped() -> list[str]:
    import jsbsim

    folder = Path(jsbsim.get_default_root_dir()) / "aircraft"
    return sorted(p.name for p in folder.iterdir() if (p / f"{p.name}.xml").is_file())


def parse_args(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--aircraft", nargs="+", help="names (default: every shipped aircraft)")
    p.add_argument("--duration", type=float, default=1.0, help="s")
    p.add_argument("--k", type=float, default=1.0, help="tolerance: K |120 - 1200 Hz| + floor")
    p.add_argument("--tracking-gain", type=float, default=1e4, help="1/s, load(tracking_gain=)")
    p.add_argument("--rtol", type=float, default=1e-9, help="simulate's rtol = atol")
    p.add_argument("--json", help="write the results here")
    return h.settings(p.parse_args(argv))


def load(name, s):
    """The model and how it was loaded, or the loader's one-line refusal."""
    options = dict(OPTIONS.get(name, {}))
    kw = dict(earth=ja.WGS84(), tracking_gain=s.tracking_gain)
    try:
        return ja.jsbsim.load(name, **kw, **options), options
    except ValueError as first:
        try:
            options["without_propulsion"] = True
            return ja.jsbsim.load(name, **kw, **options), options
        except ValueError:
            raise first from None


def condition(name) -> float:
    """The true airspeed (kt) at C_L = 0.5 for JSBSim's weight and wing area at 5 000 ft."""
    fdm = fl._fdm(name, 120)
    weight, area = fdm["inertia/weight-lbs"], fdm["metrics/Sw-sqft"]
    if not (weight > 0 and area > 0):
        raise RuntimeError(f"JSBSim reports weight {weight} lbs, wing area {area} sqft")
    return float(np.sqrt(2 * weight / (RHO_5000FT * area * LIFT_COEFFICIENT)) / 1.6878098571)


def fly(name, s) -> dict:
    t0 = time.perf_counter()
    model, options = load(name, s)
    load_s = time.perf_counter() - t0
    vt = condition(name)
    case = fl.Case(name, ALTITUDE_FT, vt, (0.0, 0.0, 0.0), options, powered=False)
    times, offsets = fl.schedule(s.duration, case.amplitudes, 0.1 * s.duration)
    ic = {"ic/h-sl-ft": ALTITUDE_FT, "ic/vt-kts": vt, "ic/gamma-deg": 0.0}
    # Engines running (as fly_jsbsim does before a trim), at half throttle.
    commands = {}
    if model.engines:
        commands = {"propulsion/set-running": -1, "propulsion/fuel_freeze": 1,
                    "fcs/throttle-cmd-norm": 0.5}  # fmt: skip
    try:
        runs = {
            rate: fl.fly_jsbsim(
                case, model, rate, ic, commands, times, offsets, s.duration, s.duration / 10
            )  # fmt: skip
            for rate in (120, 1200, 4800)
        }
    except Exception as e:  # noqa: BLE001 (JSBSim's own failure, reported as such)
        return dict(status="jsbsim failed", reason=str(e).splitlines()[0], options=options)
    start, trim, fine = runs[1200]
    t0 = time.perf_counter()
    try:
        y0 = fl.start_state(model, start, trim)
        max_steps = int(s.duration * s.tracking_gain) + 16384
        ours = fl.fly_jaxaero(model, y0, trim, times, offsets, s.duration, s.duration / 10,
                              s.rtol, max_steps)  # fmt: skip
    except (ValueError, RuntimeError) as e:
        return dict(status="jaxaero failed", reason=str(e).splitlines()[0], options=options)
    fly_s = time.perf_counter() - t0
    lat0, lon0 = start["position/lat-geod-rad"], start["position/long-gc-rad"]
    o, f, c, finer = (fl.metric(v, lat0, lon0) for v in (ours, fine, runs[120][2],
                                                          runs[4800][2]))  # fmt: skip
    error, baseline, bound = fl.compare(o, f, c, s.k)
    ratio = error / np.maximum(baseline, 1e-300)
    # JSBSim's own convergence: |1 200 − 4 800 Hz| against a quarter of |120 − 4 800 Hz|.
    step, _, quarter = fl.compare(f, finer, c, 0.25)
    status = "PASS" if np.all(error <= bound) else "FAIL"
    if np.any(step > quarter):
        status = "JSBSim unconverged"
    return dict(status=status, options=options, airspeed_kt=vt, load_s=load_s, fly_s=fly_s,
                error=error, bound=bound, ratio=ratio,
                worst=fl.SIGNALS[int(np.argmax(error / bound))],
                unconverged=fl.SIGNALS[int(np.argmax(step / quarter))],
                convergence=float(np.max(step / quarter)))  # fmt: skip


def measure(s) -> dict:
    print(f"every shipped JSBSim aircraft, {s.duration:g} s beside JSBSim; {h.uptime()}")
    out = {}
    for name in s.aircraft or shipped():
        try:
            out[name] = fly(name, s)
        except ValueError as e:  # refused by the loader
            out[name] = dict(status="refused", reason=str(e).splitlines()[0])
        except RuntimeError as e:  # JSBSim could not load or size it
            out[name] = dict(status="jsbsim failed", reason=str(e).splitlines()[0])
        r = out[name]
        print(f"{name}: {r['status']}", flush=True)
    return out


def report(s, res) -> None:
    print(f"\n{'aircraft':12s} {'status':15s} {'kt':>6s} {'compile+run s':>13s}  detail")
    for name, r in res.items():
        if r["status"] in ("PASS", "FAIL", "JSBSim unconverged"):
            how = " (without propulsion)" if r["options"].get("without_propulsion") else ""
            detail = (f"worst {r['worst']}: error/bound {np.max(r['error'] / r['bound']):.3g}"
                      + how)  # fmt: skip
            if r["status"] == "JSBSim unconverged":
                detail += (f"; JSBSim {r['unconverged']}: |1200 - 4800 Hz| / "
                           f"(|120 - 4800 Hz|/4 + floor) {r['convergence']:.3g}")  # fmt: skip
            print(f"{name:12s} {r['status']:15s} {r['airspeed_kt']:6.0f} {r['fly_s']:13.1f}  "
                  f"{detail}")  # fmt: skip
        else:
            print(f"{name:12s} {r['status']:15s} {'':6s} {'':13s}  {r['reason'][:150]}")
    counts = {k: sum(r["status"] == k for r in res.values()) for k in
              ("PASS", "FAIL", "JSBSim unconverged", "refused", "jaxaero failed",
               "jsbsim failed")}  # fmt: skip
    summary = ", ".join(f"{k} {v}" for k, v in counts.items())
    print(f"\n{len(res)} aircraft, K = {s.k:g}: {summary}")


if __name__ == "__main__":
    h.main(parse_args, measure, report, configure=lambda s: h.configure_jax(1))
