"""Presentation: the reproduction of the seed paper (data, figures, report pages)."""
