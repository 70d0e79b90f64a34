#!/usr/bin/env python
"""Issue 15's flights: JSBSim's SGS, c172x, 737 and f16 flown by ``ja.jsbsim.load`` and by
JSBSim itself, 30 s from the same trimmed start through the same 3-2-1-1 elevator, aileron
doublet and rudder doublet; per aircraft and signal, jaxaero's error against JSBSim's
1 200 Hz flight beside JSBSim's own 120-vs-1 200 Hz difference (the baseline, same run),
and a verdict: error ≤ K |120 − 1 200| + floor. Exits 1 if any aircraft fails or is
refused. See README.md.

The f16 (its FCS states from JSBSim's values at the start: no one-pass rest) passes at
K = 1 without the rudder doublet (``f16-norudder``: ratios ≤ 0.21) and FAILS with it
(ratios up to 2.7 in β, ψ, r from the doublet on, 2026-12-18): JSBSim's kinematic restarts
each frame from its output property, which the f16's yaw-load-pid writes too, so that
JSBSim's rudder follows the pid plus one frame's traverse step, not the yaw-scheduler
(README.md). K is not raised for it.

    python benchmarks/jsbsim_flights.py [--aircraft SGS c172x 737 f16 f16-norudder] [--quick]
"""

import argparse
import sys
import time
from pathlib import Path

import _harness as h
import numpy as np

import jaxaero as ja

# The flight pieces, shared with tests/test_jsbsim_flights.py (its 3-s version).
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
import jsbsim_flight_case as fl  # noqa: E402


def parse_args(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--aircraft", nargs="+", default=list(fl.CASES), choices=list(fl.CASES))
    p.add_argument("--duration", type=float, help="s (30; quick 3)")
    p.add_argument("--sample", type=float, help="s between compared samples (0.5; quick 0.25)")
    p.add_argument(
        "--ramp", type=float, help="s from one input level to the next (0.1; quick 0.04)"
    )
    p.add_argument("--k", type=float, default=1.0, help="tolerance: K |120 - 1200 Hz| + floor")
    p.add_argument("--tracking-gain", type=float, default=1e4,
                   help="1/s, load(tracking_gain=...) (1e4: actuators 0.1 ms behind)")  # fmt: skip
    p.add_argument("--rtol", type=float, default=1e-9, help="simulate's rtol = atol")
    p.add_argument("--quick", action="store_true", help="3 s flights")
    p.add_argument("--json", help="write the results here")
    return h.settings(
        h.defaults(p.parse_args(argv), duration=(3.0, 30.0), sample=(0.25, 0.5), ramp=(0.04, 0.1))
    )


def fly(s, case) -> dict:
    """One aircraft: load, start (JSBSim's trim, or jaxaero's glide trim without engines),
    JSBSim at 120 and 1 200 Hz, jaxaero, the comparison."""
    model = ja.jsbsim.load(case.name, earth=ja.WGS84(), tracking_gain=s.tracking_gain, **case.load)
    times, offsets = fl.schedule(s.duration, case.amplitudes, s.ramp)
    ic = {"ic/h-sl-ft": case.altitude_ft, "ic/vt-kts": case.airspeed_kt, "ic/gamma-deg": 0.0}
    commands = {}
    if not case.powered:
        ic, commands = fl.glide_trim(model, case)
    t0 = time.perf_counter()
    runs = {
        rate: fl.fly_jsbsim(case, model, rate, ic, commands, times, offsets, s.duration, s.sample)
        for rate in (120, 1200)
    }
    t_jsbsim = time.perf_counter() - t0
    start, trim, fine = runs[1200]
    y0 = fl.start_state(model, start, trim)
    t0 = time.perf_counter()
    # An explicit solver's step is bounded to about 3/k by the tracking gain k: room for 1/k.
    max_steps = int(s.duration * s.tracking_gain) + 16384
    ours = fl.fly_jaxaero(model, y0, trim, times, offsets, s.duration, s.sample, s.rtol, max_steps)
    t_jaxaero = time.perf_counter() - t0
    lat0, lon0 = start["position/lat-geod-rad"], start["position/long-gc-rad"]
    o, f, c = (fl.metric(v, lat0, lon0) for v in (ours, fine, runs[120][2]))
    error, baseline, bound = fl.compare(o, f, c, s.k)
    return dict(error=error, baseline=baseline, bound=bound, ok=bool(np.all(error <= bound)),
                jsbsim_s=t_jsbsim, jaxaero_s=t_jaxaero,
                motion=np.ptp(fl.unwrapped(f), axis=0))  # fmt: skip


def measure(s) -> dict:
    print(f"jaxaero.jsbsim against JSBSim, {s.duration:g} s flights; {h.uptime()}", flush=True)
    out = {}
    for name in s.aircraft:
        case = fl.CASES[name]
        try:
            out[name] = fly(s, case)
        except ValueError as e:  # refused by the loader: the reason, one line
            out[name] = dict(ok=False, refused=str(e))
        print(f"{name}: {'refused' if 'refused' in out[name] else 'flown'}", flush=True)
    return out


def report(s, res) -> None:
    for name, r in res.items():
        if "refused" in r:
            print(f"\n== {name}: REFUSED by ja.jsbsim.load: {r['refused']}")
            continue
        print(f"\n== {name}: {'PASS' if r['ok'] else 'FAIL'} (JSBSim 120 + 1 200 Hz "
              f"{r['jsbsim_s']:.1f} s, jaxaero compile + run {r['jaxaero_s']:.1f} s)")  # fmt: skip
        print(f"{'signal':9s} {'unit':6s} {'error':>10s} {'|120-1200|':>11s} {'bound':>10s} "
              f"{'ratio':>6s} {'range':>10s}")  # fmt: skip
        for i, n in enumerate(fl.SIGNALS):
            e, b, bd = r["error"][i], r["baseline"][i], r["bound"][i]
            verdict = "" if e <= bd else "FAIL"
            print(f"{n:9s} {fl.UNITS[i]:6s} {e:10.3e} {b:11.3e} {bd:10.3e} "
                  f"{e / max(b, 1e-300):6.2f} {r['motion'][i]:10.3e} {verdict}")  # fmt: skip
    failed = [n for n, r in res.items() if not r["ok"]]
    print(f"\nK = {s.k:g}, tracking gain {s.tracking_gain:g}/s: "
          + ("all pass" if not failed else f"failed or refused: {', '.join(failed)}"))  # fmt: skip


def main() -> int:
    s = parse_args()
    h.configure_jax(1)
    res = measure(s)
    report(s, res)
    print(f"\n{h.uptime()}", flush=True)
    h.write_json(s.json, res, s)
    return 0 if all(r["ok"] for r in res.values()) else 1


if __name__ == "__main__":
    sys.exit(main())
