"""The velocity command that makes the controller's next position: the pure rules.

Standard library only. :mod:`vopf_runtime.integrations.irsim` (ir-sim's
behaviour) and :mod:`vopf_runtime.integrations.ros` (the ROS node) both turn a
:meth:`vopf_runtime.Controller.step` into a velocity with these functions, so
the two integrations share one rule (docs/irsim.md, "Step from speed").

``(dx, dy)`` is the step the controller asks for (next position minus the
current one, world frame) [m], ``heading`` the robot's heading [rad] and ``dt``
the time in which to make the step [s].
"""

from __future__ import annotations

import math

__all__ = ["ALIGN_DEFAULT", "diff_command", "omni_command"]

ALIGN_DEFAULT = 0.5  # [rad] heading error within which a diff robot moves forward


def diff_command(
    dx: float,
    dy: float,
    heading: float,
    dt: float,
    v_max: float,
    w_max: float,
    gain: float,
    align: float,
) -> tuple[float, float]:
    """Differential drive: ``(v, omega)`` [m/s, rad/s] toward the step ``(dx, dy)``.

    Turn toward the step direction and move only when roughly aligned: with
    ``e`` the heading error to the step direction (wrapped to (-pi, pi]),
    ``omega = clip(gain * e, +-w_max)`` and ``v = clip(|step| / dt * cos(e), 0,
    v_max)`` when ``|e| <= align``, else ``v = 0`` (turn on the spot). Never
    reverses; a zero step gives ``(0, 0)``.
    """
    length = math.hypot(dx, dy)
    if length == 0.0:
        return 0.0, 0.0
    e = math.atan2(dy, dx) - heading
    e = math.atan2(math.sin(e), math.cos(e))  # wrapped to (-pi, pi]
    omega = max(-w_max, min(w_max, gain * e))
    v = 0.0
    if abs(e) <= align:
        v = max(0.0, min(v_max, length / dt * math.cos(e)))
    return v, omega


def omni_command(
    dx: float, dy: float, heading: float, dt: float, vx_max: float, vy_max: float
) -> tuple[float, float]:
    """Omnidirectional drive: body-frame ``(vx, vy)`` [m/s] that make the step in ``dt``.

    ``(dx, dy) / dt`` turned into the body frame (forward, left) and scaled
    down as a whole, its direction kept, until ``|vx| <= vx_max`` and ``|vy|
    <= vy_max``.
    """
    c = math.cos(heading)
    s = math.sin(heading)
    vx = (c * dx + s * dy) / dt
    vy = (c * dy - s * dx) / dt
    scale = 1.0
    if abs(vx) > vx_max:
        scale = min(scale, vx_max / abs(vx))
    if abs(vy) > vy_max:
        scale = min(scale, vy_max / abs(vy))
    return vx * scale, vy * scale
