"""The solver and adjoint options of ``identify``: defaults, checks, the names of the
``jaxaero fit`` configuration, and the keywords they replace (deprecated)."""

import diffrax
import optax
import optimistix as optx

from .._deprecation import deprecated

TOL = 1e-4  # the solver's rtol and atol, on the normalised parameters and the residuals
LEARNING_RATE = 0.02  # of the Adam the name "optax" stands for
SOLVER_NAMES = ("levenberg_marquardt", "gauss_newton", "optax")
ADJOINTS = {"fwd": diffrax.ForwardMode(), "rev": diffrax.RecursiveCheckpointAdjoint()}
DEFAULT_ADJOINT = ADJOINTS["fwd"]


def solver_named(name: str, tol: float = TOL, learning_rate: float = LEARNING_RATE):
    """The solver object a configuration name stands for (``SOLVER_NAMES``)."""
    if name == "levenberg_marquardt":
        return optx.LevenbergMarquardt(rtol=tol, atol=tol)
    if name == "gauss_newton":
        return optx.GaussNewton(rtol=tol, atol=tol)
    return optax.adam(learning_rate)


DEFAULT_SOLVER = solver_named("levenberg_marquardt")


def check_options(solver, adjoint) -> None:
    """A ``ValueError`` for a solver or an adjoint of a kind ``identify`` does not take."""
    if not isinstance(solver, optax.GradientTransformation | optx.AbstractGaussNewton):
        raise ValueError(
            "identify(solver=...) must be an optimistix least-squares solver of the "
            "Gauss-Newton family (optx.LevenbergMarquardt(rtol=1e-4, atol=1e-4), "
            "optx.GaussNewton, optx.Dogleg, ...) or an optax.GradientTransformation "
            f"(optax.adam(0.02)); got {type(solver).__name__}."
        )
    if not isinstance(adjoint, diffrax.ForwardMode | diffrax.RecursiveCheckpointAdjoint):
        raise ValueError(
            "identify(adjoint=...) must be diffrax.ForwardMode() (forward-mode Jacobians) or "
            f"diffrax.RecursiveCheckpointAdjoint() (reverse mode); got {type(adjoint).__name__}."
        )


def _deprecated(old: str, new: str, example: str, given_new: bool) -> None:
    if given_new:
        raise ValueError(f"identify: pass {new}= or the deprecated {old}=, not both.")
    deprecated(
        f"identify({old}=...) is deprecated; pass {new}= instead, e.g. {new}={example}; "
        "the old keyword goes in the next release."
    )


def replace_deprecated(solver, adjoint, dt0, *, optimizer, tol, learning_rate, jac, dt):
    """``(solver, adjoint, dt0)`` with the deprecated keywords (those not ``None``) turned
    into them, each with a ``DeprecationWarning``; a ``ValueError`` for an old keyword
    given with its new one."""
    given = solver is not DEFAULT_SOLVER
    if optimizer is not None:
        if optimizer not in SOLVER_NAMES:
            raise ValueError(
                f"identify: optimizer must be one of {', '.join(SOLVER_NAMES)}; got {optimizer!r}."
            )
        example = {
            "levenberg_marquardt": "optx.LevenbergMarquardt(rtol=1e-4, atol=1e-4)",
            "gauss_newton": "optx.GaussNewton(rtol=1e-4, atol=1e-4)",
        }.get(optimizer, "optax.adam(0.02)")
        _deprecated("optimizer", "solver", example, given)
    if tol is not None:
        _deprecated("tol", "solver", f"optx.LevenbergMarquardt(rtol={tol}, atol={tol})", given)
    if learning_rate is not None:
        _deprecated("learning_rate", "solver", f"optax.adam({learning_rate})", given)
    if not (optimizer is None and tol is None and learning_rate is None):
        solver = solver_named(
            "levenberg_marquardt" if optimizer is None else optimizer,
            TOL if tol is None else float(tol),
            LEARNING_RATE if learning_rate is None else float(learning_rate),
        )
    if jac is not None:
        example = (
            "diffrax.RecursiveCheckpointAdjoint()" if jac == "rev" else "diffrax.ForwardMode()"
        )
        _deprecated("jac", "adjoint", example, adjoint is not DEFAULT_ADJOINT)
        if jac not in ADJOINTS:
            raise ValueError(f"identify: jac must be 'fwd' or 'rev'; got {jac!r}.")
        adjoint = ADJOINTS[jac]
    if dt is not None:
        _deprecated("dt", "dt0", f"{dt} (a fixed integration step, s)", dt0 is not None)
        dt0 = dt
    return solver, adjoint, dt0
