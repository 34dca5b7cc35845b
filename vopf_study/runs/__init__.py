"""Run directories: a study parsed, computed and written, resumable after a kill."""
