"""A run that cannot succeed: no progress toward the goal over a long travel.

The robot is *stuck* when it has travelled :func:`budget` [m] since it last came
``progress`` [m] closer to the goal than it had ever been in this run. With the
local-minimum escape (:mod:`vopf_runtime.escape`) the budget is ``window + 6
give_up``: time for the escape to notice it is stuck and then to follow the
boundary all the way round both ways, three times, without coming any closer. On
the bundled BARN worlds with the shipped tables (which keep a clearance and
follow walls with a hand on them), the longest such stretch of a run that still
reached its goal within 4000 moves was 163 m (disc sensing, barn-190) and 146 m
(lidar, barn-114), against the default budget of 182 m (docs/model.md).

A rollout (:mod:`vopf_study`) ends there as ``stuck``; a
:class:`~vopf_runtime.Controller` reports the status, for a supervisor to act on
(say, by asking a global planner for another way). Scalar Python over
numbers; :mod:`vopf_study` compiles the same function.
"""

from __future__ import annotations

from collections.abc import MutableSequence

BEST, SINCE = 0, 1  # the state: best goal distance this run [m], travel since [m]
STATE_SIZE = 2
GIVE_UPS = 6.0  # boundary follows of give_up each that the budget allows after the window


def budget(window: float, give_up: float) -> float:
    """Travel without progress after which a run counts as stuck [m]."""
    return window + GIVE_UPS * give_up


def start(state: MutableSequence[float], goal_distance: float) -> None:
    """A new run, ``goal_distance`` [m] from its goal."""
    state[BEST] = goal_distance
    state[SINCE] = 0.0


def watch(
    state: MutableSequence[float], goal_distance: float, step: float, progress: float, limit: float
) -> bool:
    """After a move of ``step`` [m] that left the robot ``goal_distance`` [m] from its goal:
    True once it has travelled more than ``limit`` [m] without coming ``progress`` [m]
    closer than its best."""
    if goal_distance < state[BEST] - progress:
        state[BEST] = goal_distance
        state[SINCE] = 0.0
        return False
    state[SINCE] += step
    return state[SINCE] > limit  # never with an infinite limit
