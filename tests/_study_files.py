"""Small study files for the tests: each runs in about a second."""

from __future__ import annotations

from pathlib import Path

PAPER_R = 0.35  # [m] section 3.4's robot radius (conftest's paper_setting)
PAPER_BOUNDS = {"lambda_bounds": (0.01, 0.99), "eta_bounds": (0.0, 6.0)}  # its study's bounds

SWEEP = """
[study]
kind = "sweep"
name = "tiny_sweep"
section = "3.3"
seed = 3

[scene]
builtin = "paper-figure-2"

[sweep]
lambda_count = 19
eta_bounds = [1.0, 6.0]
eta_count = 11

[[case]]
label = "d040"
robot_diameter = 0.4
step_size = 0.1
margin_factor = 1.0
paper_lambda = 0.64
lambda_eta = true
figures = ["figure_5", "figure_3", "figure_6"]

[[sensitivity]]
label = "window-a-to-b"
choice = "window"
case = "d040"
window = "a-to-b"
"""

PARETO = """
[study]
kind = "pareto"
name = "tiny_pareto"
section = "3.4"
seed = 5

[pareto]
step_levels = 3

[nsga]
pop_size = 30
n_gen = 8

[grid]
lambda_count = 25
eta_count = 25

[[robot]]
label = "r035"
robot_diameter = 0.7
margin_factor = 0.75

[figure_8]
robot = "r035"
lambda_values = [0.3, 0.6, 0.9]
eta_values = [1.0, 5.0]

[figure_9]
robot = "r035"
"""


def write(folder: Path, name: str, text: str) -> Path:
    path = folder / name
    path.write_text(text, encoding="utf-8")
    return path
