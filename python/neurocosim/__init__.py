"""neurocosim: FMI co-simulation components for neural-network model-based process control."""

__version__ = "0.1.0"


def simulate_ssp(*args, **kwargs):
    """`neurocosim.master.simulate_ssp` (imported on first use)."""
    from .master import simulate_ssp as run

    return run(*args, **kwargs)
