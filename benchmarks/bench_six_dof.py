#!/usr/bin/env python
"""All the F-16 benchmarks in turn, each in its own process: accuracy and the tolerance,
speed against JSBSim, the vector-field ceiling, the gradient, the set-up variants, and
NASA's DAVE-ML F-16 against the hand-written one (``bench_six_dof_daveml.py``: needs
``../shared/nesc``, skipped without it).

    python benchmarks/bench_six_dof.py [--quick] [--json-dir DIR]   # about 15 min on 2 cores
"""

import sys

import _harness as h

if __name__ == "__main__":
    scripts = ("accuracy", "vs_jsbsim", "ceiling", "gradient", "variants", "daveml")
    sys.exit(h.run_all("six_dof", scripts, slow=("gradient", "variants"), doc=__doc__))
