"""The runtime controller as a ROS 1 node, ``vopf_local_planner`` (rospy; docs/ros.md).

Run it as ``vopf ros`` or ``python -m vopf_runtime.integrations.ros``, with the
usual ROS arguments (``_robot_radius:=0.25``, ``scan:=/other``, ``__name:=...``).
Imported on demand only: ``import vopf_runtime`` never imports this module or
rospy, and the core of the node (:class:`LocalPlanner`, :func:`read_settings`,
:func:`scan_points`) is plain Python that runs without ROS.

Every tick of the control rate (``~rate``, on ROS time, so simulated time when
``/use_sim_time`` is set) the node takes the newest ``sensor_msgs/LaserScan``
(``~scan_topic``, default ``/front/scan``: the BARN challenge's Jackal) and
``nav_msgs/Odometry`` (``~odom_topic``, default ``/odometry/filtered``), turns
the scan's returns into points in the odometry frame (the robot's pose, then the
laser's pose in the robot's frame: ``~laser_pose`` or tf), asks
:meth:`vopf_runtime.Controller.step` for the next position toward the goal
(``/move_base_simple/goal`` or ``~goal``) and publishes the velocity that
reaches it (``geometry_msgs/Twist`` on ``~cmd_topic``, default ``/cmd_vel``),
with the differential-drive rule of the ir-sim integration
(:func:`vopf_runtime.integrations._drive.diff_command`), or the omnidirectional
one with ``~drive: omni``. It publishes a zero Twist when there is no goal, at
the goal, when the scan or the odometry is stale (``~timeout``) or malformed,
and when the controller is ``stalled`` or the robot is ``stuck``; its status
goes to ``~status`` (``std_msgs/String``, one JSON object per tick).

rospy comes from the system (Debian's ``python3-rospy`` and message packages),
not from pip: when ``import rospy`` fails, :func:`import_ros` appends the
folders of ``VOPF_ROS_PYTHONPATH`` (default ``/usr/lib/python3/dist-packages``)
to the END of ``sys.path`` and tries again, so that pip's packages keep
precedence.
"""

from __future__ import annotations

import json
import math
import os
import sys
import threading
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple

import vopf_runtime
from vopf_runtime.controller import Controller, StepResult
from vopf_runtime.integrations._drive import ALIGN_DEFAULT, diff_command, omni_command
from vopf_runtime.table import ParameterTable, TableError

__all__ = [
    "NODE",
    "ROS_PATH_DEFAULT",
    "Command",
    "LocalPlanner",
    "ParamError",
    "RosUnavailable",
    "ScanError",
    "Settings",
    "import_ros",
    "main",
    "read_settings",
    "scan_points",
]

NODE = "vopf_local_planner"
ROS_PATH_DEFAULT = "/usr/lib/python3/dist-packages"  # where Debian's python3-rospy installs
DRIVES = ("diff", "omni")


class RosUnavailable(ImportError):
    """rospy (or a message package) cannot be imported."""


class ParamError(ValueError):
    """A parameter of the node is missing, of the wrong type or out of range."""


class ScanError(ValueError):
    """A LaserScan that does not describe itself consistently."""


def import_ros() -> Any:
    """``rospy``, importing it from the system's folders if pip's Python lacks it.

    Tries ``import rospy``; on failure appends each folder of the environment
    variable ``VOPF_ROS_PYTHONPATH`` (``os.pathsep``-separated, default
    ``/usr/lib/python3/dist-packages``) not yet on ``sys.path`` to its end and
    tries again. Raises :class:`RosUnavailable` saying what was tried.
    """
    try:  # rospy (Debian's ROS 1 packages) only when the node runs: vopf_runtime stays stdlib
        import rospy
    except ImportError:
        extra = os.environ.get("VOPF_ROS_PYTHONPATH", ROS_PATH_DEFAULT)
        for folder in (f for f in extra.split(os.pathsep) if f):
            if folder not in sys.path and os.path.isdir(folder):
                sys.path.append(folder)
        try:  # again, with Debian's dist-packages at the end of sys.path
            import rospy
        except ImportError as exc:
            raise RosUnavailable(
                f"expected rospy (ROS 1) to be importable, from this Python or from "
                f"VOPF_ROS_PYTHONPATH={extra!r} (on Debian: apt-get install ros-core python3-rospy "
                f"python3-sensor-msgs python3-nav-msgs python3-geometry-msgs); found: {exc}"
            ) from None
    return rospy


# --- parameters -----------------------------------------------------------------------


@dataclass(frozen=True)
class Settings:
    """The node's parameters, checked (docs/ros.md has the table)."""

    table: str = "default"
    robot_radius: float = 0.2
    scan_topic: str = "/front/scan"
    odom_topic: str = "/odometry/filtered"
    cmd_topic: str = "/cmd_vel"
    goal_topic: str = "/move_base_simple/goal"
    goal: tuple[float, float] | None = None
    rate: float = 10.0
    max_speed: float = 0.5
    max_turn_rate: float = 1.5
    max_lateral_speed: float | None = None
    drive: str = "diff"
    turn_gain: float | None = None
    align: float = ALIGN_DEFAULT
    escape: bool | None = None
    zeta: float = vopf_runtime.ZETA_DEFAULT
    rho0: float = vopf_runtime.RHO0_DEFAULT
    timeout: float = 0.5
    laser_pose: tuple[float, float, float] | None = None
    base_frame: str = "base_link"
    tf_timeout: float = 1.0
    stuck_time: float = 10.0
    stuck_radius: float | None = None
    marker: bool = False
    sync_wait: float = 0.0

    @property
    def period(self) -> float:
        return 1.0 / self.rate

    @property
    def step_size(self) -> float:
        """The controller's step [m]: ``max_speed`` x the control period."""
        return self.max_speed / self.rate

    @property
    def gain(self) -> float:
        return self.turn_gain if self.turn_gain is not None else self.rate

    @property
    def lateral_max(self) -> float:
        return self.max_lateral_speed if self.max_lateral_speed is not None else self.max_speed

    @property
    def stuck_within(self) -> float:
        return self.stuck_radius if self.stuck_radius is not None else self.robot_radius


_UNSET = object()


def _found(value: Any) -> str:
    return f"{value!r:.80}" if not isinstance(value, str) else repr(value[:80])


def _param_number(name: str, value: Any, *, low: float = 0.0, strict: bool = True,
                  unit: str = "") -> float:  # fmt: skip
    bound = f"> {low:g}" if strict else f">= {low:g}"
    expected = f"expected a number {bound}{' ' + unit if unit else ''}"
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ParamError(f"parameter ~{name}: {expected}; found {_found(value)}")
    x = float(value)
    if not math.isfinite(x) or (strict and not x > low) or (not strict and not x >= low):
        raise ParamError(f"parameter ~{name}: {expected}; found {_found(value)}")
    return x


def _param_text(name: str, value: Any) -> str:
    if not isinstance(value, str) or not value.strip():
        raise ParamError(f"parameter ~{name}: expected a non-empty string; found {_found(value)}")
    return value.strip()


def _param_vector(name: str, value: Any, n: int, what: str) -> tuple[float, ...]:
    if isinstance(value, str):
        try:
            value = json.loads(value)
        except ValueError:
            pass
    ok = isinstance(value, (list, tuple)) and len(value) == n
    ok = ok and all(not isinstance(v, bool) and isinstance(v, (int, float)) for v in value)
    ok = ok and all(math.isfinite(float(v)) for v in value)
    if not ok:
        raise ParamError(
            f"parameter ~{name}: expected a list of {n} finite numbers {what}; "
            f"found {_found(value)}"
        )
    return tuple(float(v) for v in value)


def read_settings(get: Callable[[str, Any], Any], names: Sequence[str] = ()) -> Settings:
    """The node's :class:`Settings` from ``get(name, default)`` (``rospy.get_param('~' + name)``).

    ``names`` are the private parameters set on the server (without ``~``):
    one the node does not know (a typo) is refused. Raises :class:`ParamError`
    naming the first bad parameter, what was expected and what was found.
    """
    d = Settings()
    known = sorted(d.__dict__)
    unknown = sorted(set(names) - set(known))
    if unknown:
        raise ParamError(
            f"parameter ~{unknown[0]}: unknown to {NODE}; expected one of "
            f"{', '.join(known)}" + (f" (also unknown: {unknown[1:]})" if unknown[1:] else "")
        )

    def raw(name: str) -> Any:
        return get(name, _UNSET)

    kw: dict[str, Any] = {}
    for name in ("table", "scan_topic", "odom_topic", "cmd_topic", "goal_topic", "base_frame"):
        v = raw(name)
        if v is not _UNSET:
            kw[name] = _param_text(name, v)
    positives = {"robot_radius": "[m]", "rate": "[Hz]", "max_speed": "[m/s]",
                 "max_turn_rate": "[rad/s]", "max_lateral_speed": "[m/s]", "turn_gain": "[1/s]",
                 "align": "[rad]", "rho0": "[m]", "timeout": "[s]", "tf_timeout": "[s]",
                 "stuck_radius": "[m]"}  # fmt: skip
    for name, unit in positives.items():
        v = raw(name)
        if v is not _UNSET:
            kw[name] = _param_number(name, v, unit=unit)
    for name, unit in {"zeta": "", "stuck_time": "[s] (0: never stuck)",
                       "sync_wait": "[s] (0: off)"}.items():  # fmt: skip
        v = raw(name)
        if v is not _UNSET:
            kw[name] = _param_number(name, v, strict=False, unit=unit)
    v = raw("drive")
    if v is not _UNSET:
        if v not in DRIVES:
            raise ParamError(f"parameter ~drive: expected one of {list(DRIVES)}; found {_found(v)}")
        kw["drive"] = v
    for name in ("escape", "marker"):
        v = raw(name)
        if v is _UNSET or (name == "escape" and v in (None, "", "table")):
            continue
        if not isinstance(v, bool):
            allowed = "true, false or 'table' (as the table says)" if name == "escape" else (
                "true or false")  # fmt: skip
            raise ParamError(f"parameter ~{name}: expected {allowed}; found {_found(v)}")
        kw[name] = v
    v = raw("goal")
    if v is not _UNSET and v not in (None, ""):
        kw["goal"] = _param_vector("goal", v, 2, "[x, y] [m] in the odometry frame")
    v = raw("laser_pose")
    if v is not _UNSET and v not in (None, ""):
        kw["laser_pose"] = _param_vector(
            "laser_pose", v, 3, "[x, y, yaw] [m, m, rad]: the laser in the robot's frame"
        )
    s = Settings(**{**d.__dict__, **kw})
    if s.align > math.pi:
        raise ParamError(f"parameter ~align: expected a number in (0, pi] [rad]; found {s.align!r}")
    return s


def resolve_table(name: str) -> ParameterTable:
    """``default`` (the lidar-trained shipped table), ``default-lidar``, ``paper`` or a file."""
    if name in ("default", "default-lidar"):
        return vopf_runtime.shipped_table("default-lidar")
    if name == "paper":
        return vopf_runtime.shipped_table("paper")
    return vopf_runtime.load_table(name)


def build_controller(s: Settings) -> Controller:
    """The controller the settings describe; :class:`ParamError` naming ~table or its kin."""
    try:
        table = resolve_table(s.table)
    except (TableError, OSError, ValueError) as exc:
        raise ParamError(
            f"parameter ~table: expected 'default', 'paper' or a table file; {exc}"
        ) from None
    try:
        # the node senses with a lidar: the disc memory (it remembers discs) stays off
        return Controller(table, s.robot_radius, sensing_range=math.inf, escape=s.escape,
                          zeta=s.zeta, rho0=s.rho0, memory=False)  # fmt: skip
    except (TableError, ValueError) as exc:
        raise ParamError(f"parameters ~table and ~robot_radius: {exc}") from None


# --- the scan ----------------------------------------------------------------------------


def yaw_of(q: Any) -> float:
    """The yaw [rad] of a quaternion with attributes ``x, y, z, w``."""
    x, y, z, w = float(q.x), float(q.y), float(q.z), float(q.w)
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def compose(
    a: tuple[float, float, float], b: tuple[float, float, float]
) -> tuple[float, float, float]:
    """The planar pose ``b`` (given in ``a``'s frame) in ``a``'s parent frame."""
    c = math.cos(a[2])
    s = math.sin(a[2])
    return a[0] + c * b[0] - s * b[1], a[1] + s * b[0] + c * b[1], a[2] + b[2]


def _scan_number(name: str, value: Any) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ScanError(f"malformed scan: `{name}` must be a number; got {_found(value)}") from None
    if not math.isfinite(x):
        raise ScanError(f"malformed scan: `{name}` must be a finite number; got {x!r}")
    return x


def scan_points(
    scan: Any, laser: tuple[float, float, float], reach: float
) -> list[tuple[float, float]]:
    """The returns of a ``sensor_msgs/LaserScan`` as points in the odometry frame [m].

    ``laser`` is the laser's pose in the odometry frame (the robot's pose
    composed with the laser's pose in the robot's frame); returns farther than
    ``reach`` [m] are dropped (:attr:`vopf_runtime.Controller.reach`). NaN and
    infinite ranges are no return (REP 117). Raises :class:`ScanError` when
    the scan contradicts itself: a non-finite angle or range limit, a zero
    angle increment, a number of ranges that does not match its angles, as
    many intensities as ranges when there are any, or a negative range.
    """
    angle_min = _scan_number("angle_min", scan.angle_min)
    angle_max = _scan_number("angle_max", scan.angle_max)
    increment = _scan_number("angle_increment", scan.angle_increment)
    range_min = _scan_number("range_min", scan.range_min)
    range_max = _scan_number("range_max", scan.range_max)
    if increment == 0.0:
        raise ScanError("malformed scan: `angle_increment` must not be 0")
    if not range_max > 0.0 or range_min < 0.0 or range_min > range_max:
        raise ScanError(
            f"malformed scan: expected 0 <= range_min <= range_max, range_max > 0; got "
            f"range_min {range_min!r}, range_max {range_max!r}"
        )
    ranges = scan.ranges
    n = len(ranges)
    expected = (angle_max - angle_min) / increment + 1.0
    if abs(n - expected) > 1.0 + 1e-6:
        raise ScanError(
            f"malformed scan: expected {expected:.1f} ranges ((angle_max - angle_min) / "
            f"angle_increment + 1); found {n}"
        )
    intensities = getattr(scan, "intensities", None) or ()
    if len(intensities) not in (0, n):
        raise ScanError(
            f"malformed scan: expected 0 or {n} intensities (one per range); found "
            f"{len(intensities)}"
        )
    try:
        return vopf_runtime.scan_to_points(
            laser[0], laser[1], laser[2], angle_min, increment, ranges,
            min(range_max, reach), range_min=range_min,
        )  # fmt: skip
    except ValueError as exc:
        raise ScanError(f"malformed scan: {str(exc).removeprefix('scan_to_points(): ')}") from None


# --- the node's decisions, without ROS ----------------------------------------------------


class Command(NamedTuple):
    """One tick's decision: the Twist's ``vx``, ``vy``, ``omega`` and the status published.

    ``status`` is one of ``idle`` (no goal), ``moving``, ``reached``,
    ``stalled``, ``stuck``, ``stale_scan``, ``stale_odometry``, ``error``;
    every status but ``moving`` comes with a zero command. ``target`` is the
    field's next position (odometry frame) when the controller stepped.
    """

    vx: float
    vy: float
    omega: float
    status: str
    detail: Mapping[str, Any]
    target: tuple[float, float] | None = None

    def message(self, stamp: float, **extra: Any) -> str:
        """The JSON text published on ``~status``."""
        doc = {"status": self.status, "stamp": round(stamp, 6), **self.detail, **extra}
        return json.dumps(doc)


def _zero(status: str, **detail: Any) -> Command:
    return Command(0.0, 0.0, 0.0, status, detail)


class LocalPlanner:
    """The node's logic: data in, a :class:`Command` per tick out. No ROS here.

    Feed it with :meth:`set_goal`, and call :meth:`tick` at the control rate
    with the time, the newest scan with its time and the laser's pose in the
    robot's frame, and the newest pose ``(x, y, yaw)`` with its time.
    """

    def __init__(self, settings: Settings, controller: Controller | None = None) -> None:
        self.s = settings
        self.controller = controller if controller is not None else build_controller(settings)
        self.goal: tuple[float, float] | None = settings.goal
        self.done: str | None = None  # "reached" or "stuck": latched until a new goal
        self._anchor: tuple[float, float, float] | None = None
        self.last_error: str | None = None

    def set_goal(self, x: float, y: float) -> None:
        """A new goal: forget ``reached``/``stuck`` (the controller restarts its escape)."""
        if not (math.isfinite(x) and math.isfinite(y)):
            raise ValueError(f"goal: expected finite coordinates; got ({x!r}, {y!r})")
        self.goal = (float(x), float(y))
        self.done = None
        self._anchor = None

    def _stuck(self, now: float, x: float, y: float) -> bool:
        if self.s.stuck_time <= 0.0:
            return False
        a = self._anchor
        if a is None or math.hypot(x - a[1], y - a[2]) > self.s.stuck_within:
            self._anchor = (now, x, y)
            return False
        return now - a[0] >= self.s.stuck_time

    def tick(
        self,
        now: float,
        scan: Any,
        scan_time: float | None,
        laser: tuple[float, float, float] | None,
        pose: tuple[float, float, float] | None,
        pose_time: float | None,
    ) -> Command:
        """The command for time ``now`` [s]; data at least ``~timeout`` old is stale."""
        s = self.s
        if self.goal is None:
            return _zero("idle", error=None)
        goal = {"goal": list(self.goal)}
        if self.done is not None:
            return _zero(self.done, **goal)
        late = s.timeout - 1e-9  # [s] stale: as old as the timeout or older
        if pose is None or pose_time is None or now - pose_time >= late:
            self._anchor = None
            age = None if pose_time is None else round(now - pose_time, 6)
            return _zero("stale_odometry", age=age, timeout=s.timeout, **goal)
        if scan is None or scan_time is None or now - scan_time >= late:
            self._anchor = None
            age = None if scan_time is None else round(now - scan_time, 6)
            return _zero("stale_scan", age=age, timeout=s.timeout, **goal)
        if laser is None:
            text = (
                "no pose of the laser in the robot's frame: set ~laser_pose or publish a tf "
                f"from {s.base_frame!r} to the scan's frame"
            )
            return self._error(text, goal)
        try:
            points = scan_points(scan, compose(pose, laser), self.controller.reach)
        except ScanError as exc:
            return self._error(str(exc), goal)
        here = (pose[0], pose[1])
        try:
            r = self.controller.step(here, self.goal, points, s.step_size)
        except ValueError as exc:
            return self._error(f"controller: {exc}", goal)
        self.last_error = None
        clear = r.clearance - s.robot_radius  # the robot's surface to the nearest return
        detail = {
            **goal,
            "mode": r.mode,
            "escapes": r.escapes,
            "clearance": None if math.isinf(clear) else round(clear, 6),
            "distance": round(math.hypot(self.goal[0] - here[0], self.goal[1] - here[1]), 6),
        }  # fmt: skip
        if r.status == "reached":
            self.done = "reached"
            return Command(0.0, 0.0, 0.0, "reached", detail, r.position)
        if r.status == "stalled":
            return Command(0.0, 0.0, 0.0, "stalled", detail, r.position)
        if r.status == "stuck":  # the controller's rule: no progress over a long travel
            self.done = "stuck"
            return Command(0.0, 0.0, 0.0, "stuck", detail, r.position)
        if self._stuck(now, here[0], here[1]):
            self.done = "stuck"
            return Command(0.0, 0.0, 0.0, "stuck", detail, r.position)
        return self._command(r, pose, detail)

    def _command(
        self, r: StepResult, pose: tuple[float, float, float], detail: Mapping[str, Any]
    ) -> Command:
        s = self.s
        dx = r.position[0] - pose[0]
        dy = r.position[1] - pose[1]
        if s.drive == "omni":
            vx, vy = omni_command(dx, dy, pose[2], s.period, s.max_speed, s.lateral_max)
            return Command(vx, vy, 0.0, "moving", detail, r.position)
        v, w = diff_command(dx, dy, pose[2], s.period, s.max_speed, s.max_turn_rate, s.gain,
                            s.align)  # fmt: skip
        return Command(v, 0.0, w, "moving", detail, r.position)

    def _error(self, text: str, goal: Mapping[str, Any]) -> Command:
        self.last_error = text
        self._anchor = None
        return _zero("error", error=text, **goal)


# --- the ROS node -------------------------------------------------------------------------


def _stamp(rospy: Any, header: Any) -> float:
    """The message's time [s]; a zero stamp (an unstamped driver) counts as its arrival."""
    t = float(header.stamp.to_sec())
    return t if t > 0.0 else float(rospy.get_rostime().to_sec())


def _frame(name: str) -> str:
    return name.lstrip("/")


class Node:  # pragma: no cover - exercised against a roscore by tests/test_ros.py
    """rospy's side: subscriptions, the control loop, publications."""

    def __init__(self, rospy: Any, settings: Settings, planner: LocalPlanner) -> None:
        # ROS's message packages, like rospy, only once the node runs
        from geometry_msgs.msg import PoseStamped, Twist
        from nav_msgs.msg import Odometry
        from sensor_msgs.msg import LaserScan
        from std_msgs.msg import String

        self.rospy = rospy
        self.s = settings
        self.planner = planner
        self.Twist = Twist
        self.String = String
        self.scan: Any = None
        self.scan_time: float | None = None
        self.pose: tuple[float, float, float] | None = None
        self.pose_time: float | None = None
        self.odom_frame = ""
        self.lasers: dict[str, tuple[float, float, float] | None] = {}
        self._last_logged: str | None = None
        self.arrived = threading.Condition()  # notified by the scan and odometry callbacks
        self.missing = {"scan": False, "odom": False}  # ~sync_wait timed out; until the next
        self.cmd = rospy.Publisher(settings.cmd_topic, Twist, queue_size=1)
        self.status = rospy.Publisher("~status", String, queue_size=10, latch=True)
        self.marker: Any = None
        if settings.marker:
            from visualization_msgs.msg import Marker  # only for the optional rviz marker

            self.Marker = Marker
            self.marker = rospy.Publisher("~target", Marker, queue_size=1)
        self.tf_buffer: Any = None
        if settings.laser_pose is None:
            try:  # tf only when the laser's pose is not a parameter
                import tf2_ros

                self.tf_buffer = tf2_ros.Buffer()
                self._tf_listener = tf2_ros.TransformListener(self.tf_buffer)
            except ImportError:
                rospy.logwarn(
                    "tf2_ros is not importable: without ~laser_pose, only a scan in the robot's "
                    "own frame (%s) can be used",
                    settings.base_frame,
                )
        now = rospy.get_rostime().to_sec()
        self.status.publish(String(data=_zero("starting").message(now)))
        # tcp_nodelay: a scan must not wait in Nagle's buffer for the previous one's ACK
        kw = {"queue_size": 1, "tcp_nodelay": True}
        rospy.Subscriber(settings.scan_topic, LaserScan, self._on_scan, **kw)
        rospy.Subscriber(settings.odom_topic, Odometry, self._on_odom, **kw)
        rospy.Subscriber(settings.goal_topic, PoseStamped, self._on_goal, **kw)

    def _on_scan(self, msg: Any) -> None:
        with self.arrived:
            self.scan = msg
            self.scan_time = _stamp(self.rospy, msg.header)
            self.missing["scan"] = False
            self.arrived.notify_all()

    def _on_odom(self, msg: Any) -> None:
        p = msg.pose.pose
        with self.arrived:
            self.pose = (float(p.position.x), float(p.position.y), yaw_of(p.orientation))
            self.pose_time = _stamp(self.rospy, msg.header)
            self.odom_frame = _frame(msg.header.frame_id)
            self.missing["odom"] = False
            self.arrived.notify_all()

    def _wait_for_data(self, now: float) -> None:
        """``~sync_wait``: wait (wall time) for a scan and odometry stamped ``now`` or later.

        A source whose wait timed out is waited for a tenth as long until it
        sends again, so that missing data costs little at each tick.
        """
        start = time.monotonic()
        with self.arrived:
            while not self.rospy.is_shutdown():
                due = {"scan": self.scan_time, "odom": self.pose_time}
                late = [k for k, t in due.items() if t is None or t < now - 1e-9]
                if not late:
                    return
                patience = min(0.1 if self.missing[k] else 1.0 for k in late) * self.s.sync_wait
                left = start + patience - time.monotonic()
                if left <= 0.0:
                    for k in late:
                        self.missing[k] = True
                    return
                self.arrived.wait(left)

    def _on_goal(self, msg: Any) -> None:
        frame = _frame(msg.header.frame_id)
        if frame and self.odom_frame and frame != self.odom_frame:
            self.rospy.logerr("goal ignored: expected it in the odometry's frame %r; found "
                              "frame %r", self.odom_frame, frame)  # fmt: skip
            return
        try:
            self.planner.set_goal(float(msg.pose.position.x), float(msg.pose.position.y))
        except ValueError as exc:
            self.rospy.logerr("goal ignored: %s", exc)
            return
        self.rospy.loginfo("new goal (%.3f, %.3f)", *self.planner.goal)  # type: ignore[misc]

    def laser(self) -> tuple[float, float, float] | None:
        if self.s.laser_pose is not None:
            return self.s.laser_pose
        frame = _frame(self.scan.header.frame_id) if self.scan is not None else ""
        if not frame or frame == _frame(self.s.base_frame):
            return (0.0, 0.0, 0.0)
        if frame in self.lasers and self.lasers[frame] is not None:
            return self.lasers[frame]
        if self.tf_buffer is None:
            return None
        wait = self.s.tf_timeout if frame not in self.lasers else 0.0  # blocks the first time only
        self.lasers[frame] = None
        try:
            tf = self.tf_buffer.lookup_transform(
                _frame(self.s.base_frame), frame, self.rospy.Time(0), self.rospy.Duration(wait)
            )
        except Exception as exc:
            self.rospy.logwarn_throttle(5.0, f"no tf {self.s.base_frame} -> {frame}: {exc}")
            return None
        t = tf.transform
        pose = (float(t.translation.x), float(t.translation.y), yaw_of(t.rotation))
        self.lasers[frame] = pose  # the laser is fixed on the robot: looked up once
        return pose

    def tick(self) -> None:
        rospy = self.rospy
        now = rospy.get_rostime().to_sec()
        if self.s.sync_wait > 0.0:
            self._wait_for_data(now)
        with self.arrived:
            scan, scan_time, pose, pose_time = self.scan, self.scan_time, self.pose, self.pose_time
        laser = self.laser() if scan is not None else (0.0, 0.0, 0.0)
        c = self.planner.tick(now, scan, scan_time, laser, pose, pose_time)
        ages = {"scan_age": None if scan_time is None else round(now - scan_time, 6),
                "odom_age": None if pose_time is None else round(now - pose_time, 6)}  # fmt: skip
        self.status.publish(self.String(data=c.message(now, **ages)))
        twist = self.Twist()
        twist.linear.x = c.vx
        twist.linear.y = c.vy
        twist.angular.z = c.omega
        self.cmd.publish(twist)
        if c.status in ("error", "stuck", "stale_scan", "stale_odometry"):
            text = f"{c.status}: {c.detail.get('error') or ''}".rstrip(": ")
            if text != self._last_logged:
                (rospy.logerr if c.status == "error" else rospy.logwarn)(text)
        elif c.status != self._last_logged and c.status in ("reached", "stalled"):
            rospy.loginfo(c.status)
        self._last_logged = (
            f"{c.status}: {c.detail.get('error') or ''}".rstrip(": ")
            if c.status in ("error", "stuck", "stale_scan", "stale_odometry")
            else c.status
        )
        if self.marker is not None and c.target is not None:
            self._publish_marker(c.target)

    def _publish_marker(self, target: tuple[float, float]) -> None:
        m = self.Marker()
        m.header.frame_id = self.odom_frame or "odom"
        m.header.stamp = self.rospy.get_rostime()
        m.ns = NODE
        m.id = 0
        m.type = self.Marker.SPHERE
        m.action = self.Marker.ADD
        m.pose.position.x, m.pose.position.y = target
        m.pose.orientation.w = 1.0
        m.scale.x = m.scale.y = m.scale.z = 0.1
        m.color.r, m.color.g, m.color.b, m.color.a = 0.1, 0.8, 0.2, 1.0
        self.marker.publish(m)

    def spin(self) -> None:
        rospy = self.rospy
        rate = rospy.Rate(self.s.rate)
        while not rospy.is_shutdown():
            try:
                rate.sleep()
            except rospy.ROSTimeMovedBackwardsException:
                continue
            except rospy.ROSInterruptException:
                break
            try:
                self.tick()
            except Exception as exc:  # a defect of ours must not leave the robot driving
                if rospy.is_shutdown():
                    break
                rospy.logerr(f"{NODE}: tick failed: {type(exc).__name__}: {exc}")
                self.cmd.publish(self.Twist())
                now = rospy.get_rostime().to_sec()
                text = f"internal: {type(exc).__name__}: {exc}"
                self.status.publish(self.String(data=_zero("error", error=text).message(now)))
        with_zero = self.Twist()
        try:
            self.cmd.publish(with_zero)  # leave the robot standing
        except Exception:
            pass


def run(argv: Sequence[str] | None = None) -> int:  # pragma: no cover - needs a ROS master
    """Start the node (ROS arguments in ``argv``); raise ParamError/RosUnavailable on set-up."""
    rospy = import_ros()
    import rosgraph  # with rospy, once import_ros found it

    args = list(sys.argv if argv is None else argv)
    uri = os.environ.get("ROS_MASTER_URI", "http://localhost:11311")
    if not rosgraph.is_master_online():
        raise RosUnavailable(
            f"expected a ROS master at ROS_MASTER_URI={uri}; found none (start roscore)"
        )
    rospy.init_node(NODE, argv=args, disable_signals=False)

    def get(name: str, default: Any) -> Any:
        return rospy.get_param("~" + name, default)

    prefix = rospy.get_name().rstrip("/") + "/"
    names = [n[len(prefix) :] for n in rospy.get_param_names() if n.startswith(prefix)]
    settings = read_settings(get, [n for n in names if "/" not in n] + [
        n.split("/")[0] for n in names if "/" in n])  # fmt: skip
    planner = LocalPlanner(settings)
    node = Node(rospy, settings, planner)
    rospy.loginfo(
        "%s: %r; scan %s, odometry %s, commands %s at %g Hz, step %g m",
        NODE, planner.controller, settings.scan_topic, settings.odom_topic, settings.cmd_topic,
        settings.rate, settings.step_size,
    )  # fmt: skip
    node.spin()
    return 0


def main(argv: Sequence[str] | None = None, prog: str = "vopf ros") -> int:
    """Run the node; a bad parameter or a missing ROS prints one line and returns 2."""
    try:
        return run(argv)
    except (ParamError, RosUnavailable) as exc:
        if os.environ.get("VOPF_TRACEBACK"):
            raise
        print(f"{prog}: error: {exc}", file=sys.stderr, flush=True)
        return 2
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main(prog="python -m vopf_runtime.integrations.ros"))
