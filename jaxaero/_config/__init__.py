"""TOML configuration: one validator (``_keys``), one registry of names (``_registry``).

Private. ``_scenario`` reads the sweep TOML (``jaxaero sweep``; its ``[wind]`` table is
read by ``jaxaero.sampling._toml``), ``_aircraft`` an ``[aircraft]`` table of any aircraft
(``jaxaero fit``). Every key is documented in ``docs/sweep_toml.md`` and
``docs/fit_toml.md``. The modules import each other directly; this file imports nothing,
so that ``jaxaero.sampling`` can use ``_keys`` without a cycle.
"""
