"""Export Pareto sets as a parameter table (the format of :mod:`vopf_runtime.table`).

:func:`export_table` is pure: plain Pareto-set data in, a sealed table
document (a dict) out. :func:`write_table` validates a document and writes it
atomically. The policies that pick one point per step level from its Pareto
set (:data:`POLICIES`, documented in docs/runtime.md):

``min-F``
    least F = w1 * alphapath + w2 * d with w1 = w2 = 1 (the paper's eq. 8).
``knee``
    the point farthest from the straight line through the two extreme points
    of the front (least d, least alphapath), toward the ideal point, after
    normalising each objective to [0, 1] over the front (Das 1999; Deb & Gupta
    2011's "knee" by distance to the extreme line). Fronts of fewer than three
    points, or with no point strictly on the ideal side of that line, fall back
    to the least normalised sum.
``safest``
    least d (closest to the safety margin along the path); ties by least alphapath.

Ties left after these rules are broken by (d, alphapath, lambda, eta), so the
choice is deterministic.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Callable, Mapping, Sequence
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from vopf_runtime import __version__, dump_table, load_table
from vopf_runtime._atomic import atomic_write_text
from vopf_runtime.codec import seal_table
from vopf_runtime.table import SCHEMA_VERSION
from vopf_study.studies.formats import PARETO_FORMAT

__all__ = ["POLICIES", "choose", "export_table", "group_by_step", "non_dominated", "write_table"]

Point = Mapping[str, float]
POLICIES = ("min-F", "knee", "safest")
_KEYS = ("lambda", "eta", "d", "alphapath")


def _number(where: str, value: Any) -> float:
    if isinstance(value, bool):
        raise ValueError(f"export_table(): `{where}` must be a finite number; got {value!r}")
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ValueError(
            f"export_table(): `{where}` must be a finite number; got {value!r}"
        ) from None
    if not math.isfinite(x):
        raise ValueError(f"export_table(): `{where}` must be a finite number; got {x!r}")
    return x


def _points(where: str, raw: Any) -> list[dict[str, float]]:
    if isinstance(raw, (str, bytes, Mapping)) or not isinstance(raw, Sequence):
        raise ValueError(f"export_table(): `{where}` must be a list of points; got {raw!r:.60}")
    out = []
    for i, p in enumerate(raw):
        if not isinstance(p, Mapping):
            raise ValueError(
                f"export_table(): `{where}[{i}]` must be a mapping with {', '.join(_KEYS)}; "
                f"got {p!r:.60}"
            )
        missing = [k for k in _KEYS if k not in p]
        if missing:
            raise ValueError(f"export_table(): `{where}[{i}]` lacks {', '.join(missing)}")
        out.append({k: _number(f"{where}[{i}].{k}", p[k]) for k in _KEYS})
    return out


def _sort_key(p: Point) -> tuple[float, float, float, float]:
    return (p["d"], p["alphapath"], p["lambda"], p["eta"])


def non_dominated(points: Sequence[Point]) -> list[dict[str, float]]:
    """The points no other point dominates in (d, alphapath), without duplicates, sorted.

    Sorted by (d, alphapath, lambda, eta). A point dominates another if it is no
    worse in both objectives and better in one.
    """
    ordered = sorted((dict(p) for p in points), key=_sort_key)
    front: list[dict[str, float]] = []
    best_alpha = math.inf
    last: tuple[float, float] | None = None
    for p in ordered:
        objectives = (p["d"], p["alphapath"])
        if last is not None and objectives == last:
            # the same objectives as the previous kept point: not dominated, keep it
            # unless it is an exact duplicate
            if front and all(front[-1][k] == p[k] for k in _KEYS):
                continue
            front.append(p)
            continue
        if p["alphapath"] < best_alpha:
            front.append(p)
            best_alpha = p["alphapath"]
            last = objectives
    return front


def _min_f(front: Sequence[Point]) -> int:
    return min(range(len(front)), key=lambda i: (front[i]["alphapath"] + front[i]["d"], i))


def _safest(front: Sequence[Point]) -> int:
    return min(range(len(front)), key=lambda i: (front[i]["d"], front[i]["alphapath"], i))


def _knee(front: Sequence[Point]) -> int:
    d = [p["d"] for p in front]
    a = [p["alphapath"] for p in front]
    d_lo, d_hi, a_lo, a_hi = min(d), max(d), min(a), max(a)
    if len(front) < 3 or d_hi <= d_lo or a_hi <= a_lo:
        return _min_f(front)
    u = [(x - d_lo) / (d_hi - d_lo) for x in d]
    v = [(y - a_lo) / (a_hi - a_lo) for y in a]
    ia = _safest(front)  # extreme of least d: normalised (0, 1) on a proper front
    ib = min(range(len(front)), key=lambda i: (a[i], d[i], i))  # least alphapath: (1, 0)
    ax, ay, bx, by = u[ia], v[ia], u[ib], v[ib]
    length = math.hypot(bx - ax, by - ay)
    if length == 0.0:
        return _min_f(front)
    # signed distance toward the ideal point (0, 0): positive below the line A-B
    sign = 1.0 if ((bx - ax) * (0.0 - ay) - (by - ay) * (0.0 - ax)) > 0 else -1.0
    best, best_dist = -1, 0.0
    for i in range(len(front)):
        dist = sign * ((bx - ax) * (v[i] - ay) - (by - ay) * (u[i] - ax)) / length
        if dist > best_dist + 1e-12:
            best, best_dist = i, dist
    if best < 0:
        return min(range(len(front)), key=lambda i: (u[i] + v[i], i))
    return best


_POLICY_FN: dict[str, Callable[[Sequence[Point]], int]] = {
    "min-F": _min_f,
    "knee": _knee,
    "safest": _safest,
}


def choose(front: Sequence[Point], policy: str) -> int:
    """Index into ``front`` of the point ``policy`` picks (see the module docstring)."""
    if policy not in _POLICY_FN:
        raise ValueError(f"choose(): `policy` must be one of {', '.join(POLICIES)}; got {policy!r}")
    if not front:
        raise ValueError("choose(): `front` must hold at least one point; got none")
    return _POLICY_FN[policy](front)


def group_by_step(points: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """Per-step Pareto sets from points that carry their ``step_size``.

    NSGA-II over (lambda, eta, step) (the paper's section 3.4) yields one front
    whose members have different step sizes; a table wants, per step size, the
    points non-dominated *at that step size*. Each point is a mapping with
    ``step_size``, ``lambda``, ``eta``, ``d``, ``alphapath``; the result is the
    ``steps`` list of one robot for :func:`export_table`, step sizes increasing.
    """
    by_step: dict[float, list[dict[str, float]]] = {}
    for i, p in enumerate(points):
        if not isinstance(p, Mapping) or "step_size" not in p:
            raise ValueError(f"group_by_step(): `points[{i}]` must be a mapping with step_size")
        step = _number(f"points[{i}].step_size", p["step_size"])
        by_step.setdefault(step, []).extend(_points(f"points[{i}]", [p]))
    return [{"step_size": s, "pareto": non_dominated(by_step[s])} for s in sorted(by_step)]


def _generator(info: Mapping[str, Any]) -> dict[str, Any]:
    if not isinstance(info, Mapping):
        raise ValueError(f"export_table(): `generator_info` must be a mapping; got {info!r:.60}")
    known = {"package", "version", "config_sha256", "seed", "description"}
    unknown = sorted(set(info) - known)
    if unknown:
        raise ValueError(
            f"export_table(): `generator_info` has unknown key {unknown[0]!r}; "
            f"expected some of {sorted(known)}"
        )
    if "config_sha256" not in info:
        raise ValueError(
            "export_table(): `generator_info` lacks `config_sha256` (sha256 of the study file)"
        )
    return {
        "package": info.get("package", "vopf"),
        "version": info.get("version", __version__),
        "config_sha256": info["config_sha256"],
        "seed": info.get("seed"),
        "description": info.get("description", ""),
    }


def export_table(
    pareto_sets: Sequence[Mapping[str, Any]],
    policy: str,
    generator_info: Mapping[str, Any],
    *,
    created: str | None = None,
) -> dict[str, Any]:
    """Build a sealed table document from Pareto sets; pure (no I/O).

    ``pareto_sets``: one mapping per robot, ``{"robot_diameter": D, "safety_margin": M,
    "steps": [{"step_size": S, "pareto": [{"lambda", "eta", "d", "alphapath"}, ...]},
    ...], "escape"?: {...}, "margin"?, "keep"?, "noise"?}`` [m]; robots and step levels
    in any order (they are sorted); ``escape``, ``margin``, ``keep`` and ``noise`` are
    carried into the robot's entry as they are (schema 1.2). Only the
    non-dominated points of each set are kept (:func:`non_dominated`); ``policy``
    (:data:`POLICIES`) picks the chosen one. ``generator_info``: ``config_sha256``
    (required), ``seed``, ``description``, ``package``, ``version`` (default: this
    package). ``created`` (ISO 8601 with time zone) defaults to now, UTC.

    Returns the document with its ``content_sha256``; :func:`vopf_runtime.load_table`
    accepts it. Raises ``ValueError`` for bad data (an empty Pareto set included)
    and :class:`vopf_runtime.TableError` for a table the format refuses.
    """
    if policy not in POLICIES:
        raise ValueError(
            f"export_table(): `policy` must be one of {', '.join(POLICIES)}; got {policy!r}"
        )
    if isinstance(pareto_sets, (str, bytes, Mapping)) or not isinstance(pareto_sets, Sequence):
        raise ValueError(
            f"export_table(): `pareto_sets` must be a list of robots; got {pareto_sets!r:.60}"
        )
    robots: list[dict[str, Any]] = []
    for ri, robot in enumerate(pareto_sets):
        where = f"pareto_sets[{ri}]"
        if not isinstance(robot, Mapping):
            raise ValueError(f"export_table(): `{where}` must be a mapping; got {robot!r:.60}")
        for key in ("robot_diameter", "safety_margin", "steps"):
            if key not in robot:
                raise ValueError(f"export_table(): `{where}` lacks `{key}`")
        raw_steps = robot["steps"]
        if isinstance(raw_steps, (str, bytes, Mapping)) or not isinstance(raw_steps, Sequence):
            raise ValueError(f"export_table(): `{where}.steps` must be a list of step levels")
        steps: list[dict[str, Any]] = []
        for si, level in enumerate(raw_steps):
            w = f"{where}.steps[{si}]"
            if not isinstance(level, Mapping) or "step_size" not in level or "pareto" not in level:
                raise ValueError(f"export_table(): `{w}` must be a mapping with step_size, pareto")
            front = non_dominated(_points(f"{w}.pareto", level["pareto"]))
            if not front:
                raise ValueError(
                    f"export_table(): `{w}.pareto` is empty: no candidate to choose from at "
                    f"step size {level['step_size']!r}"
                )
            chosen = front[choose(front, policy)]
            steps.append(
                {
                    "step_size": _number(f"{w}.step_size", level["step_size"]),
                    **chosen,
                    "pareto": front,
                }
            )
        steps.sort(key=lambda s: s["step_size"])
        entry: dict[str, Any] = {
            "robot_diameter": _number(f"{where}.robot_diameter", robot["robot_diameter"]),
            "safety_margin": _number(f"{where}.safety_margin", robot["safety_margin"]),
            "steps": steps,
        }
        if robot.get("escape") is not None:
            entry["escape"] = dict(robot["escape"])  # validated by seal_table
        for key in ("margin", "keep", "noise"):  # schema 1.2; validated by seal_table
            if robot.get(key) is not None:
                entry[key] = robot[key]
        robots.append(entry)
    robots.sort(key=lambda r: r["robot_diameter"])
    if created is None:
        created = datetime.now(UTC).replace(microsecond=0).isoformat().replace("+00:00", "Z")
    doc: dict[str, Any] = {
        "schema_version": SCHEMA_VERSION,
        "generator": _generator(generator_info),
        "created": created,
        "policy": policy,
        "robots": robots,
    }
    return seal_table(doc)  # validates; normalised, in schema order, hash computed


def write_table(path: str | os.PathLike[str], table_dict: Mapping[str, Any]) -> Path:
    """Validate ``table_dict`` and write it to ``path`` atomically (temp file, fsync, rename).

    Written with ``allow_nan=False`` by :func:`vopf_runtime.dump_table`; raises
    :class:`vopf_runtime.TableError` for an invalid table (nothing is written),
    ``OSError`` when the file cannot be written (no partial file is left).
    """
    return atomic_write_text(path, dump_table(load_table(table_dict)))


# --- run directories: pareto.json -------------------------------------------


def read_pareto(run_dir: Path) -> tuple[dict[str, Any], dict[str, Any]]:
    """``pareto.json`` and ``run.json`` of a completed run; ValueError naming what is wrong."""
    if not run_dir.is_dir():
        raise ValueError(f"{run_dir}: not a run directory (no such folder)")
    if not (run_dir / "complete").exists():
        raise ValueError(f"{run_dir}: the run did not complete (no `complete` marker)")
    pareto_path = run_dir / "pareto.json"
    if not pareto_path.exists():
        raise ValueError(f"{run_dir}: holds no pareto.json; only Pareto studies can be exported")
    docs = []
    for path in (pareto_path, run_dir / "run.json"):
        try:
            docs.append(json.loads(path.read_text(encoding="utf-8")))
        except OSError as exc:
            raise ValueError(f"{path}: cannot read: {exc.strerror or exc}") from None
        except json.JSONDecodeError as exc:
            raise ValueError(f"{path}: invalid JSON at line {exc.lineno}: {exc.msg}") from None
    pareto, meta = docs
    if not isinstance(pareto, Mapping) or pareto.get("format") != PARETO_FORMAT:
        found = pareto.get("format") if isinstance(pareto, Mapping) else type(pareto).__name__
        raise ValueError(f"{pareto_path}: `format` must be {PARETO_FORMAT!r}; got {found!r}")
    return dict(pareto), dict(meta)


def pareto_sets_of(pareto: Mapping[str, Any]) -> list[dict[str, Any]]:
    """The robots of a ``vopf-pareto/1`` document in :func:`export_table`'s form."""
    out = []
    for robot in pareto.get("robots", []):
        entry: dict[str, Any] = {
            "robot_diameter": robot["robot_diameter"],
            "safety_margin": robot["safety_margin"],
            "steps": [
                {
                    "step_size": level["step_size"],
                    "pareto": [
                        {k: p[k] for k in ("lambda", "eta", "d", "alphapath")}
                        for p in level["points"]
                    ],
                }
                for level in robot["steps"]
            ],
        }
        for key in ("escape", "margin", "keep", "noise"):
            if robot.get(key) is not None:
                entry[key] = robot[key]
        out.append(entry)
    return out


def table_from_run(run_dir: Path, policy: str) -> dict[str, Any]:
    pareto, meta = read_pareto(run_dir)
    info = {
        "config_sha256": meta.get("config_sha256", ""),
        "seed": meta.get("seed"),
        "description": f"vopf export {run_dir.name} --policy {policy}: study "
        f"{pareto.get('study', '?')!r}, NSGA-II Pareto sets per robot and step size",
    }
    return export_table(pareto_sets_of(pareto), policy, info)
