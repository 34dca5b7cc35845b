"""Integrations of :mod:`vopf_runtime` with other people's software.

Nothing here is imported by ``import vopf_runtime``: each integration needs its
host's packages (an optional extra) and is imported on demand, for example
``import vopf_runtime.integrations.irsim`` (extra ``irsim``; see docs/irsim.md).
"""
