"""`neurocosim.master`: the co-simulation algorithm on fmpy (see algorithm.py)."""
from .algorithm import SimulationError, SimulationInterrupted, simulate_system
from .component import ComponentError
from .from_ssp import IneffectiveParameterWarning, ParameterError, simulate_ssp, system_from_ssp
from .system import ComponentSpec, ConnectionSpec, SystemSpec

__all__ = ["simulate_ssp", "system_from_ssp", "ParameterError", "IneffectiveParameterWarning", "simulate_system", "SimulationError", "SimulationInterrupted", "ComponentError", "ComponentSpec", "ConnectionSpec", "SystemSpec"]
