"""neurocosim: FMI co-simulation components for neural-network model-based process control."""

__version__ = "0.1.0"
