"""`neurocosim.master`: the co-simulation algorithm on fmpy (see algorithm.py)."""
from .algorithm import SimulationError, simulate_system
from .component import ComponentError
from .system import ComponentSpec, ConnectionSpec, SystemSpec

__all__ = ["simulate_system", "SimulationError", "ComponentError", "ComponentSpec", "ConnectionSpec", "SystemSpec"]
