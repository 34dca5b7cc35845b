"""The jitted engine: the runtime's law compiled with numba, the kernels, the spatial index,
the objectives of eqs. 5-11, and the validating wrappers ``simulate`` and ``evaluate_batch``.
"""
