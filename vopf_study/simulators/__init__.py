"""Simulated robots for the runtime's integrations: the ROS robot and its launcher.

They drive :mod:`vopf_runtime.integrations` against the project's own scenes and
sensing, for tests and demos.
"""
