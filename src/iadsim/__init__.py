"""iadsim: planar flight dynamics of an aeroshell with a flexibly attached IAD."""

__version__ = "0.1.0"  # first: modules that key stored results by it import it

from iadsim.case import Case, InitialState
from iadsim.environment import Environment
from iadsim.errors import IadsimError, InputError
from iadsim.simulate import simulate
from iadsim.solver_options import SolverOptions
from iadsim.trajectory import Trajectory
from iadsim.vehicle import Body, Interface, Vehicle

__all__ = [
    "Body", "Case", "Environment", "IadsimError", "InitialState", "InputError", "Interface",
    "SolverOptions", "Trajectory", "Vehicle", "simulate", "__version__",
]
