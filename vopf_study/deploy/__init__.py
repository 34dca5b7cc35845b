"""Deployment: Pareto sets exported as the parameter table the runtime loads."""
