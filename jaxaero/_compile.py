"""How jaxaero compiles the programs it builds for one call and runs briefly: a trim, an
identification's solves.

Such a program is compiled once per call and runs for milliseconds to seconds, so its
compilation is most of the call. With XLA's CPU fusion emitters (its default code
generation for fused loops) off, ``benchmarks/bench_identify.py``'s 20-coefficient fit
took 28.1 s on its first call against 38.0 s, its solver steps half as long, and a first
trim 10 s against 15 s (2 cores; ``benchmarks/README.md``). ``jit`` passes
``COMPILER_OPTIONS`` to each such program alone: JAX's configuration and ``XLA_FLAGS``
are untouched, as are the other programs (``simulate``'s, whose run time is what a sweep
pays for). The option is a field of XLA's debug options, which every backend parses, so
other backends should ignore it; that is not yet checked on a GPU.
"""

import functools

import equinox as eqx

COMPILER_OPTIONS = {"xla_cpu_use_fusion_emitters": False}

jit = functools.partial(eqx.filter_jit, compiler_options=COMPILER_OPTIONS)
"""``equinox.filter_jit`` with ``COMPILER_OPTIONS``."""
