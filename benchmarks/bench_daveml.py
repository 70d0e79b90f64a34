#!/usr/bin/env python
"""The old name of ``bench_six_dof_daveml.py`` (the DAVE-ML F-16 against the hand-written
one, now one of the scripts ``bench_six_dof.py`` runs); kept so that the commands written
down elsewhere still work: ``python benchmarks/bench_daveml.py --data ../shared/nesc``."""

import pathlib
import runpy

if __name__ == "__main__":
    here = pathlib.Path(__file__).with_name("bench_six_dof_daveml.py")
    runpy.run_path(str(here), run_name="__main__")
