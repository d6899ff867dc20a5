"""HyperNEAT controllers."""
