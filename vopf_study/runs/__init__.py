"""Run directories: a study parsed, computed and written, in that order; resumable after a kill."""
