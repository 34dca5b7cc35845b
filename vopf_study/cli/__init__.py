"""The ``vopf`` command: arguments, one-line errors, exit codes. The top layer.

Building the parser imports nothing heavy; numba and matplotlib load when a command runs.
"""
