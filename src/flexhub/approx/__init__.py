"""Approximate models: the seed's assumed modes and Hermite-cubic finite elements."""
