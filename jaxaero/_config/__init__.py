"""TOML configuration: one validator (``_keys``), one registry of names (``_registry``).

Private. ``_scenario`` reads the sweep TOML (``jaxaero sweep``), ``_wind`` its
``[wind]`` table (``jaxaero.sampling.WindDistribution.from_config``). The
modules import each other directly; this file imports nothing, so that
``jaxaero.sampling`` can use ``_wind`` without a cycle.
"""
