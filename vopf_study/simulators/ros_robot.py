"""A simulated robot for the ROS node: plays a ``vopf-scenes/1`` scene (docs/ros.md).

Run as ``python -m vopf_study.simulators.ros_robot`` (a ROS node, ``vopf_sim``; rospy from
the system, see :func:`vopf_runtime.integrations.ros.import_ros`), usually
through :mod:`vopf_study.simulators.ros_launch` (``vopf ros-sim``). It is the project's own
kinematic model, not a physics engine:

* **Clock.** The simulator owns ROS time: it publishes ``/clock`` (set
  ``/use_sim_time`` true for the other nodes), one step of ``1 / ~rate`` s at a
  time, and steps in lockstep with the planner: it publishes the odometry and
  the scan of time t, then ``/clock`` = t, then waits (up to ``~cmd_timeout``
  s of wall time) for the planner's Twist and status of time t, integrates the
  Twist over the step and goes on. So a run is as fast as the planner answers
  and the planner's rate and timeouts run on simulated time.
* **Robot.** A disc of ``~robot_radius``; ``~kinematics`` ``diff`` (the
  Jackal: ``linear.x``, ``angular.z``, Euler-integrated as ir-sim does) or
  ``omni`` (``linear.x``, ``linear.y`` in the body frame), clipped to
  ``~max_speed`` and ``~max_turn_rate``. It starts at the scene's start,
  facing its goal.
* **Sensors.** ``nav_msgs/Odometry`` on ``~odom_topic`` (frame ``odom`` =
  the scene's frame, child ``base_link``); a ``sensor_msgs/LaserScan`` on
  ``~scan_topic`` in ``~laser_frame``, mounted at ``~laser_pose`` on the
  robot (also published on ``/tf_static``), ray-cast exactly against the
  scene's discs by :func:`vopf_runtime.sensing.lidar_ranges` (the study's
  lidar): ``~beams`` beams over ``~fov`` (a full circle by default),
  ``~range_max``; no return reads ``inf`` (REP 117).
* **Referee.** The run ends ``collision`` when the robot's disc overlaps a
  disc, ``reached`` when its centre is within ``~goal_tolerance`` of the
  goal, ``timeout`` after ``~max_steps`` steps; ``~linger_steps`` more steps
  are played after that (the robot frozen after a collision), then the record
  (``~record``, JSON: outcome, path, commands, the planner's statuses) is
  written and the node exits.
* **Events for tests and demos.** ``~goals``: ``[[t, x, y], ...]``, a new goal
  on ``/move_base_simple/goal`` at time t; ``~faults``: ``[[t0, t1, kind],
  ...]``, from t0 to t1 the scan is ``drop`` (not published), ``short`` (half
  its ranges), ``nan_increment`` (angle_increment NaN) or ``negative`` (a
  range of -1 m), or the odometry is dropped (``drop_odom``).
"""

from __future__ import annotations

import json
import math
import os
import sys
import threading
import time
from collections.abc import Sequence
from typing import Any

from vopf_runtime._atomic import atomic_write_text
from vopf_runtime.integrations.ros import (
    ParamError,
    RosUnavailable,
    _param_number,
    _param_text,
    _param_vector,
    import_ros,
)
from vopf_runtime.sensing import beam_directions, lidar_ranges

NODE = "vopf_sim"
START = 1.0  # [s] the simulated clock's start: rospy takes time 0 for "not yet set"
FAULTS = ("drop", "short", "nan_increment", "negative", "drop_odom")
KINEMATICS = ("diff", "omni")


def _quaternion(yaw: float) -> tuple[float, float, float, float]:
    return 0.0, 0.0, math.sin(0.5 * yaw), math.cos(0.5 * yaw)


def _wrap(a: float) -> float:
    return math.atan2(math.sin(a), math.cos(a))


class Sim:
    """The world: the scene, the robot's state, the referee. No ROS here."""

    def __init__(self, scene: Any, p: dict[str, Any]) -> None:
        self.scene = scene
        self.p = p
        self.obstacles = [tuple(o) for o in scene.obstacles]
        self.radius = p["robot_radius"]
        sx, sy = scene.start
        self.goal = tuple(scene.goal)
        yaw = p["start_yaw"]
        if yaw is None:
            yaw = math.atan2(self.goal[1] - sy, self.goal[0] - sx)
        self.state = [float(sx), float(sy), float(yaw)]
        beams = p["beams"]
        fov = p["fov"]
        full = fov >= 2.0 * math.pi * (1.0 - 1e-12)
        self.increment = fov / beams if full else fov / (beams - 1)
        self.angle_min = 0.0 if full else -0.5 * fov
        self.angle_max = self.angle_min + (beams - 1) * self.increment
        self.ux = [0.0] * beams
        self.uy = [0.0] * beams

    def laser_pose(self) -> tuple[float, float, float]:
        x, y, yaw = self.state
        lx, ly, lyaw = self.p["laser_pose"]
        c, s = math.cos(yaw), math.sin(yaw)
        return x + c * lx - s * ly, y + s * lx + c * ly, yaw + lyaw

    def ranges(self) -> list[float]:
        lx, ly, lyaw = self.laser_pose()
        start = lyaw + self.angle_min
        beam_directions(start, self.increment, self.ux, self.uy)
        out = [math.inf] * len(self.ux)
        lidar_ranges(lx, ly, self.obstacles, len(self.obstacles), start, self.increment,
                     self.p["range_max"], self.ux, self.uy, out)  # fmt: skip
        return out

    def clearance(self) -> float:
        x, y = self.state[0], self.state[1]
        best = math.inf
        for ox, oy, r in self.obstacles:
            c = math.hypot(x - ox, y - oy) - r - self.radius
            if c < best:
                best = c
        return best

    def integrate(self, vx: float, vy: float, w: float, dt: float) -> None:
        vmax, wmax = self.p["max_speed"], self.p["max_turn_rate"]
        w = max(-wmax, min(wmax, w))
        x, y, yaw = self.state
        c, s = math.cos(yaw), math.sin(yaw)
        if self.p["kinematics"] == "diff":
            v = max(-vmax, min(vmax, vx))
            self.state = [x + v * c * dt, y + v * s * dt, _wrap(yaw + w * dt)]
        else:
            speed = math.hypot(vx, vy)
            if speed > vmax:
                vx, vy = vx * vmax / speed, vy * vmax / speed
            self.state = [x + (c * vx - s * vy) * dt, y + (s * vx + c * vy) * dt,
                          _wrap(yaw + w * dt)]  # fmt: skip


def read_params(get: Any) -> dict[str, Any]:
    """The simulator's parameters, checked; ParamError naming a bad one."""
    unset = object()

    def raw(name: str, default: Any) -> Any:
        v = get(name, unset)
        return default if v is unset else v

    p: dict[str, Any] = {}
    scenes = raw("scenes", None)
    if scenes is None:
        raise ParamError("parameter ~scenes: expected a vopf-scenes/1 file; found none set")
    p["scenes"] = _param_text("scenes", scenes)
    p["scene"] = raw("scene", None)
    for name, default in (("scan_topic", "/front/scan"), ("odom_topic", "/odometry/filtered"),
                          ("cmd_topic", "/cmd_vel"), ("goal_topic", "/move_base_simple/goal"),
                          ("status_topic", "/vopf_local_planner/status"),
                          ("laser_frame", "front_laser"), ("base_frame", "base_link"),
                          ("odom_frame", "odom")):  # fmt: skip
        p[name] = _param_text(name, raw(name, default))
    kin = raw("kinematics", "diff")
    if kin not in KINEMATICS:
        raise ParamError(
            f"parameter ~kinematics: expected one of {list(KINEMATICS)}; found {kin!r}"
        )
    p["kinematics"] = kin
    for name, default, unit in (("robot_radius", 0.2, "[m]"), ("rate", 10.0, "[Hz]"),
                                ("max_speed", 2.0, "[m/s]"), ("max_turn_rate", 4.0, "[rad/s]"),
                                ("fov", 2.0 * math.pi, "[rad]"), ("range_max", 2.5, "[m]"),
                                ("goal_tolerance", 0.1, "[m]"), ("cmd_timeout", 2.0, "[s]"),
                                ("startup_timeout", 60.0, "[s]")):  # fmt: skip
        p[name] = _param_number(name, raw(name, default), unit=unit)
    for name, default in (("settle", 0.002), ("start_yaw", None)):
        v = raw(name, default)
        p[name] = None if v is None else _param_number(name, v, strict=False, low=-1e9)
    for name, default in (("beams", 360), ("max_steps", 4000), ("linger_steps", 0)):
        v = raw(name, default)
        if (
            isinstance(v, bool)
            or not isinstance(v, int)
            or v < (0 if name == "linger_steps" else 1)
        ):
            raise ParamError(f"parameter ~{name}: expected an integer >= 1; found {v!r}")
        p[name] = v
    p["laser_pose"] = _param_vector("laser_pose", raw("laser_pose", [0.0, 0.0, 0.0]), 3,
                                    "[x, y, yaw] in the robot's frame")  # fmt: skip
    p["real_time"] = bool(raw("real_time", False))
    p["publish_goal"] = bool(raw("publish_goal", True))
    goals = raw("goals", [])
    if isinstance(goals, str):
        goals = json.loads(goals)
    p["goals"] = [_param_vector(f"goals[{i}]", g, 3, "[t, x, y]") for i, g in enumerate(goals)]
    faults = raw("faults", [])
    if isinstance(faults, str):
        faults = json.loads(faults)
    p["faults"] = []
    for i, f in enumerate(faults):
        if not (isinstance(f, (list, tuple)) and len(f) == 3 and f[2] in FAULTS):
            raise ParamError(f"parameter ~faults[{i}]: expected [t0, t1, kind] with kind one of "
                             f"{list(FAULTS)}; found {f!r}")  # fmt: skip
        p["faults"].append((float(f[0]), float(f[1]), str(f[2])))
    rec = raw("record", None)
    p["record"] = None if rec in (None, "") else str(rec)
    return p


class SimNode:  # pragma: no cover - exercised against a roscore by tests/test_ros.py
    def __init__(self, rospy: Any, p: dict[str, Any], sim: Sim) -> None:
        # ROS's message packages only once the node runs (rospy: import_ros)
        from geometry_msgs.msg import PoseStamped, TransformStamped, Twist
        from nav_msgs.msg import Odometry
        from rosgraph_msgs.msg import Clock
        from sensor_msgs.msg import LaserScan
        from std_msgs.msg import String

        self.rospy, self.p, self.sim = rospy, p, sim
        self.Odometry, self.LaserScan, self.Clock, self.PoseStamped = (
            Odometry, LaserScan, Clock, PoseStamped)  # fmt: skip
        self.lock = threading.Condition()
        self.cmd: tuple[float, float, float] = (0.0, 0.0, 0.0)
        self.cmd_count = 0
        self.status: dict[str, Any] = {}
        self.clock = rospy.Publisher("/clock", Clock, queue_size=10, latch=True)
        self.odom = rospy.Publisher(p["odom_topic"], Odometry, queue_size=10)
        self.scan = rospy.Publisher(p["scan_topic"], LaserScan, queue_size=10)
        self.goal = rospy.Publisher(p["goal_topic"], PoseStamped, queue_size=10, latch=True)
        kw = {"queue_size": 10, "tcp_nodelay": True}
        self.cmd_sub = rospy.Subscriber(p["cmd_topic"], Twist, self._on_cmd, **kw)
        self.status_sub = rospy.Subscriber(p["status_topic"], String, self._on_status, **kw)
        try:  # tf2_ros is optional: the laser's transform is then not broadcast
            import tf2_ros

            self._tf = tf2_ros.StaticTransformBroadcaster()
            t = TransformStamped()
            t.header.frame_id = p["base_frame"]
            t.child_frame_id = p["laser_frame"]
            lx, ly, lyaw = p["laser_pose"]
            t.transform.translation.x, t.transform.translation.y = lx, ly
            q = _quaternion(lyaw)
            (t.transform.rotation.x, t.transform.rotation.y, t.transform.rotation.z,
             t.transform.rotation.w) = q  # fmt: skip
            self._tf.sendTransform(t)
        except ImportError:
            rospy.logwarn("tf2_ros is not importable: no /tf_static for the laser")

    def _on_cmd(self, msg: Any) -> None:
        with self.lock:
            self.cmd = (float(msg.linear.x), float(msg.linear.y), float(msg.angular.z))
            self.cmd_count += 1
            self.lock.notify_all()

    def _on_status(self, msg: Any) -> None:
        try:
            status = json.loads(msg.data)
        except ValueError:
            status = {"status": "unreadable", "text": msg.data}
        with self.lock:
            self.status = status
            self.lock.notify_all()

    def _stamp(self, t: float) -> Any:
        return self.rospy.Time(nsecs=round(t * 1e9))

    def _publish_goal(self, t: float, x: float, y: float) -> None:
        g = self.PoseStamped()
        g.header.stamp = self._stamp(t)
        g.header.frame_id = self.p["odom_frame"]
        g.pose.position.x, g.pose.position.y = x, y
        g.pose.orientation.w = 1.0
        self.goal.publish(g)
        self.sim.goal = (x, y)

    def _publish_sensors(self, t: float, faults: set[str]) -> None:
        sim, p = self.sim, self.p
        stamp = self._stamp(t)
        x, y, yaw = sim.state
        if "drop_odom" not in faults:
            o = self.Odometry()
            o.header.stamp = stamp
            o.header.frame_id = p["odom_frame"]
            o.child_frame_id = p["base_frame"]
            o.pose.pose.position.x, o.pose.pose.position.y = x, y
            q = _quaternion(yaw)
            (o.pose.pose.orientation.x, o.pose.pose.orientation.y, o.pose.pose.orientation.z,
             o.pose.pose.orientation.w) = q  # fmt: skip
            self.odom.publish(o)
        if "drop" in faults:
            return
        s = self.LaserScan()
        s.header.stamp = stamp
        s.header.frame_id = p["laser_frame"]
        s.angle_min, s.angle_max, s.angle_increment = sim.angle_min, sim.angle_max, sim.increment
        s.time_increment, s.scan_time = 0.0, 1.0 / p["rate"]
        s.range_min, s.range_max = 0.0, p["range_max"]
        ranges = sim.ranges()
        if "short" in faults:
            ranges = ranges[: len(ranges) // 2]
        if "nan_increment" in faults:
            s.angle_increment = math.nan
        if "negative" in faults:
            ranges[len(ranges) // 3] = -1.0
        s.ranges = ranges
        self.scan.publish(s)

    def wait_for_planner(self) -> None:
        rospy, p = self.rospy, self.p
        deadline = time.monotonic() + p["startup_timeout"]
        pubs = [self.odom, self.scan, self.clock] + ([self.goal] if p["publish_goal"] else [])
        while not rospy.is_shutdown():
            with self.lock:
                heard = bool(self.status)  # the planner's latched status: its link is up
            connected = [*pubs, self.cmd_sub, self.status_sub]
            if heard and all(x.get_num_connections() > 0 for x in connected):
                break
            if time.monotonic() > deadline:
                raise RuntimeError(
                    f"{NODE}: no planner subscribed to {p['scan_topic']} and publishing "
                    f"{p['cmd_topic']} within {p['startup_timeout']} s"
                )
            time.sleep(0.05)
        time.sleep(0.2)  # let the planner's remaining connections settle

    def run(self) -> dict[str, Any]:
        rospy, p, sim = self.rospy, self.p, self.sim
        dt = 1.0 / p["rate"]
        dt_ns = round(dt * 1e9)
        t0_ns = round(START * 1e9)
        self.clock.publish(self.Clock(clock=rospy.Time(nsecs=t0_ns)))
        if p["publish_goal"]:
            self._publish_goal(START, *sim.goal)
        self.wait_for_planner()
        goals = sorted(p["goals"])
        rows: list[list[Any]] = []
        outcome: str | None = None
        decided_at: int | None = None
        min_clearance = sim.clearance()
        length = 0.0
        waits = 0
        first: dict[str, Any] = {}  # the first status object of each kind, as published
        wall0 = time.monotonic()
        k = 0
        while not rospy.is_shutdown():
            k += 1
            t_ns = t0_ns + k * dt_ns
            t = t_ns / 1e9
            while goals and goals[0][0] <= t + 1e-9:
                _, gx, gy = goals.pop(0)
                self._publish_goal(t, gx, gy)
            faults = {kind for t0, t1, kind in p["faults"] if t0 <= t + 1e-9 < t1}
            self._publish_sensors(t, faults)
            time.sleep(p["settle"])
            with self.lock:
                count = self.cmd_count
            self.clock.publish(self.Clock(clock=rospy.Time(nsecs=t_ns)))
            deadline = time.monotonic() + p["cmd_timeout"]
            with self.lock:
                while not rospy.is_shutdown():
                    fresh = self.cmd_count > count
                    stamped = abs(float(self.status.get("stamp", -1.0)) - t) < 1e-6
                    if fresh and stamped:
                        break
                    left = deadline - time.monotonic()
                    if left <= 0:
                        waits += 1
                        break
                    self.lock.wait(left)
                cmd = self.cmd
                status = dict(self.status)
            first.setdefault(str(status.get("status")), status)
            x, y, yaw = sim.state
            rows.append([round(t, 6), x, y, yaw, *cmd, status.get("status"),
                         status.get("error"), status.get("scan_age"),
                         status.get("odom_age")])  # fmt: skip
            if outcome != "collision":
                sim.integrate(*cmd, dt)
                nx, ny = sim.state[0], sim.state[1]
                length += math.hypot(nx - x, ny - y)
            c = sim.clearance()
            min_clearance = min(min_clearance, c)
            if outcome is None:
                if c < 0.0:
                    outcome = "collision"
                elif (
                    math.hypot(sim.state[0] - sim.goal[0], sim.state[1] - sim.goal[1])
                    <= (p["goal_tolerance"])
                ):
                    outcome = "reached"
                elif k >= p["max_steps"]:
                    outcome = "timeout"
                if outcome is not None:
                    decided_at = k
            if (
                outcome is not None
                and decided_at is not None
                and k - decided_at >= p["linger_steps"]
            ):
                break
            if p["real_time"]:
                behind = wall0 + k * dt - time.monotonic()
                if behind > 0:
                    time.sleep(behind)
        steps = decided_at if decided_at is not None else k
        return {
            "scene": sim.scene.name,
            "outcome": outcome or "interrupted",
            "steps": steps,
            "time": round(steps * dt, 6),
            "start_time": START,
            "min_clearance": min_clearance,
            "path_length": length,
            "goal": list(sim.goal),
            "final": list(sim.state),
            "missed_commands": waits,
            "first_status": first,
            "columns": [
                "t",
                "x",
                "y",
                "yaw",
                "vx",
                "vy",
                "omega",
                "status",
                "error",
                "scan_age",
                "odom_age",
            ],
            "rows": rows,
        }


def run(argv: Sequence[str] | None = None) -> int:  # pragma: no cover - needs a ROS master
    rospy = import_ros()
    from vopf_study.scenes.format import load_scenes  # numpy, after ROS is found

    rospy.init_node(NODE, argv=list(sys.argv if argv is None else argv), disable_rostime=True)
    p = read_params(lambda name, default: rospy.get_param("~" + name, default))
    scenes = load_scenes(p["scenes"])
    if p["scene"] is None:
        scene = scenes[0]
    else:
        by_name = {s.name: s for s in scenes}
        if p["scene"] not in by_name:
            raise ParamError(f"parameter ~scene: expected one of the file's scenes "
                             f"{sorted(by_name)[:8]}...; found {p['scene']!r}")  # fmt: skip
        scene = by_name[p["scene"]]
    node = SimNode(rospy, p, Sim(scene, p))
    record = node.run()
    if p["record"] is not None:
        atomic_write_text(p["record"], json.dumps(record))
    rospy.loginfo("%s: %s after %d steps", NODE, record["outcome"], record["steps"])
    rospy.signal_shutdown("done")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    try:
        return run(argv)
    except (ParamError, RosUnavailable, ValueError, OSError, RuntimeError) as exc:
        if os.environ.get("VOPF_TRACEBACK"):
            raise
        print(f"{NODE}: error: {exc}", file=sys.stderr, flush=True)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
