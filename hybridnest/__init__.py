"""hybridnest: unconstrained 2D irregular nesting (minimum bounding rectangle, free rotation)."""

from . import budget  # first: a command's budget starts when it is imported
from .api import solve
from .errors import InputError
from .instance import Instance, Item, load_instance
from .solution import Solution, load_solution

__all__ = ["solve", "load_instance", "load_solution", "Instance", "Item", "Solution", "InputError"]
__version__ = "0.1.0"
