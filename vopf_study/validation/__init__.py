"""Validation: the planners (ours and the baselines) over many scenes, and their metrics."""
