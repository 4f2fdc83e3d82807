"""Studies across models and systems: convergence of the approximations towards the exact model."""
