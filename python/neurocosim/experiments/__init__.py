"""Named experiments on the FMUs and their comparison with the published results."""
