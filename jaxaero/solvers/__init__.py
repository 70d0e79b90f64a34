"""ODE solvers tuned for many small flights in one ``vmap``."""

from ._solvers import UnrolledTsit5 as UnrolledTsit5
