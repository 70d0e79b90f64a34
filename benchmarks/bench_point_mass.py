#!/usr/bin/env python
"""All the point-mass benchmarks in turn, each in its own process: throughput against the
vector-field ceiling and SciPy, accuracy at equal tolerance, the set-up variants, the profile.

    python benchmarks/bench_point_mass.py [--quick] [--json-dir DIR]   # several minutes
"""

import sys

import _harness as h

if __name__ == "__main__":
    scripts = ("throughput", "accuracy", "variants", "profile")
    sys.exit(h.run_all("point_mass", scripts, slow=("variants", "profile"), doc=__doc__))
