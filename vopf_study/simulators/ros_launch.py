"""A Python launcher: roscore, the simulated robot and the planner for one scene.

:class:`RosMaster` starts ``roscore`` on loopback on a free port (its own
``ROS_HOME`` and logs in a temporary folder); :func:`run_scene` sets the
parameters of both nodes on it, starts ``python -m vopf_study.simulators.ros_robot`` and
``python -m vopf_runtime.integrations.ros`` with ``/use_sim_time`` true, waits
for the simulator's verdict and stops the planner. The nodes run on this very
Python (``sys.executable``) with this environment: each finds rospy through
:func:`vopf_runtime.integrations.ros.import_ros` (the system's folders appended
to the end of ``sys.path``), never through ``PYTHONPATH``, which would put them
before pip's packages. ``vopf ros-sim`` is its
command line (docs/ros.md). Standard library only; it talks to the master
through its XML-RPC API.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
import xmlrpc.client
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from vopf_runtime.integrations.ros import NODE

SIM_NODE = "vopf_sim"
# [s] wall time the planner waits at a tick for the scan and odometry of that tick's time
# (~sync_wait): the simulator publishes them just before the clock, and on a loaded machine
# they may arrive just after it; the wait makes every tick see its own data (the lockstep's
# premise). A source that timed out is waited for a tenth as long until it sends again (a
# dropped scan costs 0.1 s a tick).
SYNC_WAIT = 1.0
# [s] wall time the simulator waits at a tick for the planner's command (its ~cmd_timeout;
# 2 s when it runs alone): simulated time stands still meanwhile, so a longer wait changes
# no run, while a shared machine that holds the planner for over 2 s (seen once in CI, a
# command counted missed in barn-158) would otherwise make the simulator go on without it.
CMD_WAIT = 10.0
CALLER = "/vopf_launch"


def scenes_from_irsim_worlds(paths: Sequence[str | os.PathLike[str]]) -> dict[str, Any]:
    """ir-sim world files as one vopf-scenes/1 document (needs PyYAML: the extra irsim).

    Each world gives a scene named after its file: its first robot's start and
    goal, and its obstacles, which must be circles (as the BARN worlds of
    ``studies/irsim/barn/`` are). Raises ``ValueError`` naming a world it cannot
    read that way.
    """
    try:  # PyYAML (with the irsim extra) only to read ir-sim worlds
        import yaml
    except ImportError as exc:
        raise ValueError(
            f"reading an ir-sim world needs PyYAML (pip install 'vopf[irsim]'); found: {exc}"
        ) from None
    scenes = []
    for path in map(Path, paths):
        try:
            world = yaml.safe_load(path.read_text(encoding="utf-8"))
            robot = world["robot"][0]
            start, goal = robot["state"][:2], robot["goal"][:2]
            discs = []
            for group in world.get("obstacle") or []:
                shape = group["shape"]
                if shape.get("name") != "circle":
                    raise ValueError(f"expected circle obstacles; found {shape.get('name')!r}")
                discs += [[float(st[0]), float(st[1]), float(shape["radius"])]
                          for st in group["state"]]  # fmt: skip
        except (OSError, yaml.YAMLError, KeyError, IndexError, TypeError, ValueError) as exc:
            raise ValueError(f"{path}: expected an ir-sim world of circles; {exc}") from None
        scenes.append({"name": path.stem, "start": start, "goal": goal, "obstacles": discs})
    return {"format": "vopf-scenes/1", "source": ", ".join(map(str, paths)),
            "note": "the start, goal and circles of ir-sim worlds",
            "units": "metres; obstacles are [x, y, radius] discs", "scenes": scenes}  # fmt: skip


def free_port() -> int:
    """A TCP port free on loopback now (the kernel's pick)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class RosMaster:
    """``roscore -p PORT`` on 127.0.0.1, stopped (its process group) on :meth:`close`."""

    def __init__(self, port: int | None = None, *, startup: float = 30.0) -> None:
        roscore = shutil.which("roscore")
        if roscore is None:
            raise OSError(
                "expected `roscore` on PATH (on Debian: apt-get install ros-core); found none"
            )
        self.port = port if port is not None else free_port()
        self.uri = f"http://127.0.0.1:{self.port}"
        self.home = tempfile.mkdtemp(prefix="vopf-ros-")
        self.env = {
            **os.environ,
            "ROS_MASTER_URI": self.uri,
            "ROS_IP": "127.0.0.1",
            "ROS_HOSTNAME": "127.0.0.1",
            "ROS_HOME": self.home,
            "ROS_LOG_DIR": os.path.join(self.home, "log"),
            "PYTHONUNBUFFERED": "1",
        }
        self.env.pop("ROS_NAMESPACE", None)
        self.log = tempfile.TemporaryFile(dir=self.home)  # roscore's output, for errors
        self.proc = subprocess.Popen(
            [roscore, "-p", str(self.port)], env=self.env, stdout=self.log,
            stderr=subprocess.STDOUT, start_new_session=True,
        )  # fmt: skip
        self.api = xmlrpc.client.ServerProxy(self.uri)
        deadline = time.monotonic() + startup
        while True:
            try:
                code, _, _ = self.api.getPid(CALLER)
                if code == 1 and self._has_rosout():
                    break
            except OSError:
                pass
            if self.proc.poll() is not None or time.monotonic() > deadline:
                self.close()
                raise OSError(f"roscore -p {self.port} did not come up: {_tail(self.log)}")
            time.sleep(0.1)

    def _has_rosout(self) -> bool:
        code, _, nodes = self.api.lookupNode(CALLER, "/rosout")
        return bool(code == 1 and nodes)

    def set_params(self, prefix: str, params: Mapping[str, Any]) -> None:
        """Set ``prefix/name`` for each item (``prefix`` e.g. ``/vopf_local_planner``)."""
        try:
            self.api.deleteParam(CALLER, prefix)
        except xmlrpc.client.Fault:
            pass
        for name, value in params.items():
            if value is not None:
                self.api.setParam(CALLER, f"{prefix}/{name}", value)

    def close(self) -> None:
        if self.proc.poll() is None:
            try:
                os.killpg(self.proc.pid, signal.SIGINT)
                self.proc.wait(timeout=10)
            except (subprocess.TimeoutExpired, ProcessLookupError):
                try:
                    os.killpg(self.proc.pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
                self.proc.wait()
        self.log.close()
        shutil.rmtree(self.home, ignore_errors=True)

    def __enter__(self) -> RosMaster:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _stop(proc: subprocess.Popen[bytes]) -> None:
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def start_node(
    master: RosMaster, params: Mapping[str, Any], *args: str, log: Any = None
) -> subprocess.Popen[bytes]:
    """Start the planner node on ``master`` with ``params`` (its private parameters).

    Its output goes to the open file ``log`` (default: a pipe).
    """
    master.set_params(f"/{NODE}", params)
    out = log if log is not None else subprocess.PIPE
    return subprocess.Popen(
        [sys.executable, "-m", "vopf_runtime.integrations.ros", *args], env=master.env,
        stdout=out, stderr=subprocess.STDOUT if log is not None else subprocess.PIPE,
    )  # fmt: skip


def run_scene(
    master: RosMaster,
    scenes: str | os.PathLike[str],
    scene: str | None = None,
    *,
    node: Mapping[str, Any] | None = None,
    sim: Mapping[str, Any] | None = None,
    timeout: float = 300.0,
) -> dict[str, Any]:
    """Play ``scene`` of a vopf-scenes/1 file with the planner; the simulator's record.

    ``node`` and ``sim`` are the two nodes' private parameters (docs/ros.md);
    ``/use_sim_time`` is set. The record has the outcome (``reached``,
    ``collision``, ``timeout``), the steps, the path and, under ``"node_log"``,
    the planner's output. Raises ``RuntimeError`` if a node fails.
    """
    master.api.setParam(CALLER, "/use_sim_time", True)
    with tempfile.TemporaryDirectory(prefix="vopf-ros-run-") as tmp:
        record = Path(tmp) / "record.json"
        sim_params = {"scenes": os.fspath(Path(scenes).resolve()), "scene": scene,
                      "record": str(record), "cmd_timeout": CMD_WAIT, **(sim or {})}  # fmt: skip
        for key in ("goals", "faults"):
            if key in sim_params and not isinstance(sim_params[key], str):
                sim_params[key] = json.dumps(sim_params[key])
        node_params = {"sync_wait": SYNC_WAIT, **(node or {})}
        for key in ("laser_pose", "goal"):
            if key in node_params and not isinstance(node_params[key], str):
                node_params[key] = list(node_params[key])
        if "robot_radius" in sim_params and "robot_radius" not in node_params:
            node_params["robot_radius"] = sim_params["robot_radius"]
        master.set_params(f"/{SIM_NODE}", sim_params)
        with tempfile.TemporaryFile(dir=tmp) as nlog, tempfile.TemporaryFile(dir=tmp) as slog:
            planner = start_node(master, node_params, log=nlog)
            simulator = subprocess.Popen(
                [sys.executable, "-m", "vopf_study.simulators.ros_robot"], env=master.env,
                stdout=slog,
                stderr=subprocess.STDOUT,
            )  # fmt: skip
            try:
                deadline = time.monotonic() + timeout
                while simulator.poll() is None:
                    if planner.poll() is not None:  # e.g. a bad parameter: say so at once
                        raise RuntimeError(f"the planner exited ({planner.returncode}): "
                                           f"{_error_line(nlog)}")  # fmt: skip
                    if time.monotonic() > deadline:
                        raise RuntimeError(f"the simulator did not finish within {timeout} s; "
                                           f"{_tail(slog)}")  # fmt: skip
                    time.sleep(0.05)
                if planner.poll() is not None:
                    raise RuntimeError(f"the planner exited early ({planner.returncode}): "
                                       f"{_error_line(nlog)}")  # fmt: skip
                if simulator.returncode != 0 or not record.exists():
                    raise RuntimeError(f"the simulator failed ({simulator.returncode}): "
                                       f"{_tail(slog)}")  # fmt: skip
                result: dict[str, Any] = json.loads(record.read_text())
            finally:
                _stop(planner)
                _stop(simulator)
            result["node_log"] = _tail(nlog, 0)
        result["planner_exit"] = planner.returncode
        return result


def _error_line(log: Any) -> str:
    """The node's one-line error (``...: error: ...``), else the end of its output."""
    text = _tail(log, 0)
    errors = [line for line in text.splitlines() if ": error: " in line]
    return errors[-1] if errors else text[-2000:]


def _tail(log: Any, n: int = 2000) -> str:
    """The end of a process's output file (``n`` characters; 0: all of it)."""
    log.flush()
    log.seek(0)
    text: str = log.read().decode(errors="replace").strip()
    return text[-n:] if n else text
