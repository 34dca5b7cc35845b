"""Scenes: the vopf-scenes/1 format, the paper's test cases, the procedural generators.

The bottom layer of vopf_study: it imports only vopf_runtime.
"""
