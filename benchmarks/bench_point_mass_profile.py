#!/usr/bin/env python
"""Where the point-mass solve's XLA time goes, by source line: one run of each float64
throughput program (sharded, one device, with turbulence) under ``jax.profiler``, op times
summed by category (vector field, solver machinery, cross-device sync) and by library line.

    python benchmarks/bench_point_mass_profile.py [--sizes 10000]
"""

import argparse
import collections
import glob
import os
import re
import shutil
import tempfile

import _harness as h
import _point_mass as pm
import jax


def parse_args(argv=None) -> tuple:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    pm.add_flight_args(p)
    return pm.defaults(p.parse_args(argv), [1, 100, 1000, 10000])


def _hlo_sources(hlo_text: str):
    """Instruction name -> stack frame, and the frame tables, from an HLO module's text."""
    section, files, funcs, locs, frames = None, {}, {}, {}, {}
    for raw in hlo_text.splitlines():
        line = raw.strip()
        if line in ("FileNames", "FunctionNames", "FileLocations", "StackFrames"):
            section = line
            continue
        if section in ("FileNames", "FunctionNames"):
            m = re.match(r'(\d+) "(.*)"$', line)
            if m:
                (files if section == "FileNames" else funcs)[int(m[1])] = m[2]
        elif section == "FileLocations":
            m = re.match(r"(\d+) \{file_name_id=(\d+) function_name_id=(\d+) line=(\d+)", line)
            if m:
                locs[int(m[1])] = (files.get(int(m[2]), "?"), funcs.get(int(m[3]), "?"), int(m[4]))
        elif section == "StackFrames":
            m = re.match(r"(\d+) \{file_location_id=(\d+) parent_frame_id=(\d+)", line)
            if m:
                frames[int(m[1])] = (int(m[2]), int(m[3]))
    ops = {
        m[1]: int(m[2]) for m in re.finditer(r"%([\w.\-]+) = [^\n]*?stack_frame_id=(\d+)", hlo_text)
    }
    return ops, frames, locs


def _frame_chain(frame_id, frames, locs):
    """Source locations of a stack frame, innermost first (parent ids are 1-based, 0 = none)."""
    chain, seen = [], set()
    while frame_id in frames and frame_id not in seen:
        seen.add(frame_id)
        loc, parent = frames[frame_id]
        chain.append(locs.get(loc, ("?", "?", 0)))
        frame_id = parent - 1
    return chain


def _short(loc) -> str:
    path, func, line = loc
    if "/jaxaero/" in path:
        path = "jaxaero/" + path.split("/jaxaero/", 1)[1]
    elif "site-packages/" in path:
        path = path.split("site-packages/", 1)[1]
    return f"{path}:{line} ({func.split('.')[-1]})"


def _classify(chain):
    """(category, innermost relevant source line) of an op's stack."""
    short = _short
    mine = [loc for loc in chain if "/jaxaero/" in loc[0]]
    if any("vector_field" in loc[1] for loc in mine):
        return "vector field (jaxaero)", short(mine[0])
    if any(loc[1].endswith("outputs") for loc in mine):
        return "outputs (jaxaero)", short(mine[0])
    for lib in ("diffrax", "equinox", "optimistix", "lineax"):
        inner = [loc for loc in chain if f"/{lib}/" in loc[0]]
        if inner:
            return f"{lib} (solver machinery)", short(inner[0])
    if mine:
        return "other jaxaero", short(mine[0])
    return "no source (XLA-inserted copies)", "-"


def profile_breakdown(compiled, *args, top: int = 14) -> dict:
    """Run once under jax.profiler; sum XLA op times by category and by source line."""

    tmp = tempfile.mkdtemp(prefix="jaxaero_profile_")
    try:
        with jax.profiler.trace(tmp):
            jax.block_until_ready(compiled(*args))
        (pb,) = glob.glob(os.path.join(tmp, "**", "*.xplane.pb"), recursive=True)[:1]
        data = jax.profiler.ProfileData.from_file(pb)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    op_ns = collections.Counter()
    for plane in data.planes:
        for line in plane.lines:
            if line.name == "python":
                continue
            for ev in line.events:
                name = ev.name
                if (
                    "Thunk" in name
                    or name.startswith(("while", "conditional", "call"))
                    or " " in name
                ):
                    continue  # containers (their bodies are counted op by op) and runtime events
                op_ns[name] += ev.duration_ns
    ops, frames, locs = _hlo_sources(compiled.as_text())
    by_cat, by_src = collections.Counter(), collections.Counter()
    for name, ns in op_ns.items():
        chain = _frame_chain(ops[name], frames, locs) if name in ops else []
        cat, src = _classify(chain)
        if name.startswith(("all-reduce", "all-gather", "Rendezvous", "collective")):
            cat = "cross-device sync (all-reduce, incl. waiting)"
        by_cat[cat] += ns
        by_src[(cat, src, name.rstrip("0123456789.").rstrip("."))] += ns


def measure(s) -> dict:
    pm.header(s, "profile by source line")
    f, sizes = pm.flight(), sorted(set(s.sizes))
    n_turb = max([n for n in sizes if n <= 1000] or [min(sizes)])
    programs = (
        ("shear+gust", max(sizes), True),
        ("shear+gust", max(sizes), False),
        ("+turbulence", n_turb, True),
    )
    results = {}
    for family, n, sharded in programs:
        w = pm.build_winds(max(max(sizes), s.scipy_n), s.seed, family, s.modes)
        run = pm.run_config(f, s, family, "float64", h.take(w, slice(0, n)), sharded=sharded)
        name = f"{family} float64 N={n}" + ("" if sharded else ", one XLA device")
        results[name] = profile_breakdown(run.compiled, run.winds) | dict(run_s=run.stats["run_s"])
    return results


def report(s, results: dict) -> None:
    for name, prof in results.items():
        print(
            f"\nProfile ({name}; best run {prof['run_s']:.3f} s, one more under "
            f"jax.profiler): {prof['total_op_s']:.2f} s of XLA op time (summed over "
            "threads), by category:"
        )
        for cat, share in prof["categories"]:
            print(f"  {100 * share:5.1f} %  {cat}")
        print(
            "  top source lines (innermost jaxaero line for the vector field, else the library's):"
        )
        for cat, src, op, share in prof["top"]:
            print(f"  {100 * share:5.1f} %  {cat.split(' (')[0]:<14} {src:<62} {op}")


if __name__ == "__main__":
    h.main(parse_args, measure, report, pm.configure)
