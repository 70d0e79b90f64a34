"""How jaxaero compiles the programs it builds for one call and runs briefly: a trim, an
identification's solves.

Such a program is compiled once per call and runs for milliseconds to seconds, so its
compilation is most of the call. XLA's CPU fusion emitters (its default code generation
for fused loops) compile these programs a third slower than its older emitters, and the
programs they make run no faster (identification: slower), as measured by
``benchmarks/bench_identify.py`` (``benchmarks/README.md`` has the figures). ``jit``
passes ``COMPILER_OPTIONS`` to each such program alone: JAX's configuration and
``XLA_FLAGS`` are untouched, as are the other programs (``simulate``'s, whose run time
is what a sweep pays for), and an option of the CPU compiler is ignored by the other
backends.
"""

import functools

import equinox as eqx

COMPILER_OPTIONS = {"xla_cpu_use_fusion_emitters": False}

jit = functools.partial(eqx.filter_jit, compiler_options=COMPILER_OPTIONS)
"""``equinox.filter_jit`` with ``COMPILER_OPTIONS``."""
