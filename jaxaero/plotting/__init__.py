"""Plots of Monte Carlo sweeps and single flights, written as PNG files."""

from .._sweep import dispersion_ellipse as dispersion_ellipse
from .._sweep import rank_sensitivities as rank_sensitivities
from ._plotting import plot_sweep as plot_sweep
from ._plotting import plot_trajectory as plot_trajectory
from ._plotting import sweep_figures as sweep_figures
from ._plotting import trajectory_figure as trajectory_figure
