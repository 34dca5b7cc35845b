"""Optimisation: the pymoo problem, Algorithm 1 (NSGA-II), the reference grid, the lambda
sweeps, checkpoints of the algorithm's state, and evaluation on a Dask cluster.
"""
