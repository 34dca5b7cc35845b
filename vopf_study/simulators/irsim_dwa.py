"""The DWA peer as an ir-sim behaviour, ``dwa`` (``vopf irsim --scenes ... --baselines dwa``).

Importing this module registers the class behaviour ``dwa`` for ir-sim's
differential-drive robots (``diff``). Each step it reads the robot's lidar as
the ``vopf`` behaviour does (:func:`vopf_runtime.integrations.irsim.scan_points`),
grows each hit by the kept clearance, and asks the dynamic window approach
(:func:`vopf_runtime.dwa.command`, compiled: ``vopf_study.engine.law.dwa_command``)
for the command, from the pose ir-sim reports and its own last command, exactly
as the kernel's rollout does (docs/peers.md). Options: ``clearance_gain``,
``speed_gain``, ``horizon`` [s], ``v_samples``, ``w_samples``, ``keep`` [m]; by
default the shipped DWA table's entry for the robot's diameter and top speed.

It imports ir-sim (and numba) when imported: only the ir-sim workers do.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from irsim.lib.behavior.behavior_registry import behaviors_class_map, register_behavior_class

from vopf_runtime.dwa import FIELDS, DwaGains
from vopf_runtime.integrations.irsim import scan_points
from vopf_study.engine.law import dwa_command

__all__ = ["BEHAVIOR", "DwaBehavior"]

BEHAVIOR = "dwa"
_OPTIONS = (*FIELDS, "keep")  # the gains, and the kept clearance [m]
_REACH = 2.5  # [m] hits farther than this are not passed on (ir-sim's lidar range, 2.5 m)


class DwaBehavior:
    """ir-sim's class-based behaviour ``dwa``: one instance per robot, called every step."""

    def __init__(self, object_info: Any = None, **options: Any) -> None:
        self.object_info = object_info
        unknown = sorted(set(options) - set(_OPTIONS) - {"name", "target_roles"})
        self.unknown = unknown  # ir-sim swallows errors raised here: raised at the first step
        gains = {k: options[k] for k in FIELDS if k in options}
        self.gains_options = gains
        self.keep = float(options.get("keep", 0.0))
        self.gains: DwaGains | None = None
        self.v = 0.0
        self.omega = 0.0
        self.steps = 0
        self.last = None  # the drive loop reads a StepResult here; the DWA has none

    def __call__(self, ego_object: Any, external_objects: Any = None, **_: Any) -> Any:
        ego = ego_object
        if self.gains is None:
            if self.unknown:
                raise ValueError(
                    f"dwa behaviour: unknown option {self.unknown[0]!r}; expected some of "
                    f"{', '.join(_OPTIONS)}"
                )
            self.gains = DwaGains(**self.gains_options)
        goal = getattr(ego, "goal", None)
        if goal is None or getattr(ego, "arrive", False):
            return np.zeros((2, 1))
        state = np.asarray(ego.state, dtype=float).ravel()
        x, y, theta = float(state[0]), float(state[1]), float(state[2])
        g = np.asarray(goal, dtype=float).ravel()
        points = scan_points(ego, _REACH)
        obstacles = np.full((max(len(points), 1), 3), self.keep)  # each hit grown by keep
        clearance = math.inf
        if points:
            obstacles[: len(points), :2] = points
            clearance = min(math.hypot(px - x, py - y) for px, py in points) - self.keep
        vmax = np.asarray(ego.info.vel_max, dtype=float).ravel()
        acce = np.asarray(ego.info.acce, dtype=float).ravel()
        radius = float(ego.radius)
        dt = float(ego._world_param.step_time)
        g_ = self.gains
        self.v, self.omega = dwa_command(
            x, y, theta, self.v, self.omega, float(g[0]), float(g[1]), obstacles, len(points),
            radius, clearance, float(vmax[0]), float(vmax[1]), float(acce[0]), float(acce[1]), dt,
            g_.clearance_gain, g_.speed_gain, g_.horizon, g_.v_samples, g_.w_samples,
        )  # fmt: skip
        self.steps += 1
        return np.array([[self.v], [self.omega]])


def _register() -> None:
    key = ("diff", BEHAVIOR)
    if behaviors_class_map.get(key) is DwaBehavior:
        return
    behaviors_class_map.pop(key, None)  # a reloaded module replaces its own class
    register_behavior_class("diff", BEHAVIOR)(DwaBehavior)


_register()
