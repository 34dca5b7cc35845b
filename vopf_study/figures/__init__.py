"""Figures: drawn from results alone (they compute nothing) and written as PNG atomically."""
