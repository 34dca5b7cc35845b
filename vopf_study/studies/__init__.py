"""Studies: study files (TOML, read into frozen dataclasses) and their computations, in memory.

Nothing here writes a file: :mod:`vopf_study.runs` does.
"""
