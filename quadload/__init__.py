"""quadload: a quadrotor with a cable-suspended payload in Dryden wind, simulated and analysed.

The package is layered: ``quadload`` holds the system (parameters, model, wind, controllers,
trajectories, simulator, scenarios; numpy, scipy and numba only) and ``analysis`` the checks of the
paper's claims (python-control, cvxpy, matplotlib). Importing ``quadload`` imports nothing heavy;
import the submodules you need, e.g. ``from quadload import dynamics``.
"""

__version__ = "0.1.0"
