"""ir-sim's own behaviours as peers of ours (``vopf irsim --scenes ... --baselines rvo,sfm,dash``).

Each baseline is a behaviour registered in ir-sim's behaviour registry
(``irsim.lib.behavior.behavior_registry``) that drives the same robot, in the
same worlds (:func:`vopf_runtime.integrations.irsim.scene_world`), through the
same loop (:func:`vopf_runtime.integrations.irsim.run_scene`) as the ``vopf``
behaviour. Unlike ours, ir-sim's behaviours do not sense: ir-sim hands them its
objects, so they know every obstacle's true position and radius.

:data:`BASELINES` maps a name (the planner's name in ``metrics.json`` and the
prefix of its ``scenes.csv`` columns) to a :class:`Baseline`: the ir-sim
behaviour, its default options (a mapping, or a function of the run's
:class:`~vopf_study.validation.irsim_pool.IrsimSettings`), a description, the
option keys it reads (``None``: not checked) and the module that registers it
(``None``: ir-sim's own). Adding a behaviour of ours is one entry, e.g.::

    "dwa": Baseline("dwa", {}, "our DWA", module="vopf_runtime.integrations.dwa"),

This module imports neither numpy nor ir-sim.
"""

from __future__ import annotations

import dataclasses
import importlib
import json
import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from vopf_runtime.dwa import FIELDS as DWA_FIELDS
from vopf_study.validation.irsim_pool import IrsimSettings

__all__ = [
    "BASELINES",
    "Baseline",
    "baseline_settings",
    "check_registered",
    "parse_baselines",
    "parse_options",
    "parse_value",
    "top_speed",
]

Defaults = Mapping[str, Any] | Callable[[IrsimSettings], Mapping[str, Any]]


@dataclass(frozen=True)
class Baseline:
    """One baseline: ir-sim's ``behavior`` with ``defaults`` (a mapping, or a function of
    the run's settings), ``description``; ``accepts``: the option keys the behaviour reads
    (``None``: any); ``module``: imported before the world is built, to register it."""

    behavior: str
    defaults: Defaults = field(default_factory=dict)
    description: str = ""
    accepts: frozenset[str] | None = None
    module: str | None = None

    def options(self, settings: IrsimSettings) -> dict[str, Any]:
        """The default options of a run with ``settings``."""
        d = self.defaults(settings) if callable(self.defaults) else self.defaults
        return dict(d)


def top_speed(settings: IrsimSettings) -> float:
    """The robot's top speed [m/s]: the unicycle's ``v_max``, else the omni robot's speed."""
    return settings.speed if settings.unicycle is None else settings.unicycle.v_max


def _rvo(settings: IrsimSettings) -> dict[str, Any]:
    v = top_speed(settings)
    # static obstacles take no share of the avoidance: the velocity obstacle, not the reciprocal
    return {"vxmax": v, "vymax": v, "mode": "vo"}


def _sfm(settings: IrsimSettings) -> dict[str, Any]:
    # the robot's body: the repulsion saturates where the discs would meet, not at the centres
    return {"vmax": top_speed(settings), "safety_radius": settings.robot_diameter / 2.0}


# ir-sim 2.12.0's keyword arguments (behavior_methods.py: _rvo_params, SFMVelocity, beh_diff_dash)
_RVO_KEYS = frozenset({"vxmax", "vymax", "acce", "factor", "mode", "neighbor_threshold"})
_SFM_KEYS = frozenset(
    {"vmax", "neighbor_threshold", "relaxation_time", "force_factor_desired",
     "force_factor_social", "force_factor_obstacle", "sigma_obstacle", "lambda_importance",
     "gamma", "n_angular", "n_velocity", "safety_radius"}
)  # fmt: skip

_DASH_KEYS = frozenset({"angle_tolerance"})  # diff only; omni's dash takes none


def _dwa(settings: IrsimSettings) -> dict[str, Any]:
    # the shipped, tuned gains for this robot and speed (vopf_runtime/data/dwa-table.json)
    from vopf_runtime.dwa import shipped_dwa_table

    entry = shipped_dwa_table().entry(settings.robot_diameter, top_speed(settings))
    return {**entry.gains.to_json(), "keep": entry.keep}


_DWA_KEYS = frozenset((*DWA_FIELDS, "keep"))  # the gains, and the kept clearance [m]

BASELINES: dict[str, Baseline] = {
    "rvo": Baseline("rvo", _rvo, "ir-sim's velocity obstacles (rvo behaviour, mode vo)", _RVO_KEYS),
    "sfm": Baseline("sfm", _sfm, "ir-sim's social force model (sfm behaviour)", _SFM_KEYS),
    "dash": Baseline("dash", {}, "ir-sim's dash: at the goal, no avoidance", _DASH_KEYS),
    "dwa": Baseline(
        "dwa",
        _dwa,
        "the dynamic window approach (Fox et al. 1997) with the shipped "
        "tuned gains, sensing with the lidar (docs/peers.md)",
        _DWA_KEYS,
        module="vopf_study.simulators.irsim_dwa",
    ),
}


def _known() -> list[str]:
    return sorted(BASELINES)


def parse_baselines(text: str, known: Sequence[str] | None = None) -> list[str]:
    """The names of ``--baselines A,B,...``, checked against ``known`` (by default the
    names of :data:`BASELINES`)."""
    known = _known() if known is None else list(known)
    names = [n.strip() for n in text.split(",")]
    for n in names:
        if n not in known:
            found = "an empty name" if not n else repr(n)
            raise ValueError(
                f"--baselines {text}: expected comma-separated names among {known}; found {found}"
            )
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise ValueError(f"--baselines {text}: expected each name once; found {twice} twice")
    return names


def _finite_only(constant: str) -> Any:
    raise ValueError(constant)  # NaN, Infinity: kept as the string given


def parse_value(text: str) -> Any:
    """A JSON number or boolean (``2``, ``0.5``, ``true``), else the string itself."""
    try:
        value = json.loads(text, parse_constant=_finite_only)
    except ValueError:
        return text
    if isinstance(value, (bool, int, float)) and not (
        isinstance(value, float) and not math.isfinite(value)
    ):
        return value
    return text


def parse_options(items: Iterable[str], names: Sequence[str]) -> dict[str, dict[str, Any]]:
    """``--baseline-option NAME.key=value`` items: per baseline, its options.

    ``NAME`` must be among ``names`` (the ``--baselines`` given) and ``key`` an option the
    behaviour reads (its :attr:`Baseline.accepts`, where known).
    """
    out: dict[str, dict[str, Any]] = {n: {} for n in names}
    for item in items:
        flag = f"--baseline-option {item}"
        head, eq, raw = item.partition("=")
        name, dot, key = head.partition(".")
        name, key = name.strip(), key.strip()
        if not (eq and dot and name and key):
            raise ValueError(f"{flag}: expected NAME.key=value (e.g. sfm.vmax=1.5); found {item!r}")
        if name not in BASELINES:
            raise ValueError(f"{flag}: expected a baseline among {_known()}; found {name!r}")
        if name not in out:
            raise ValueError(
                f"{flag}: expected an option of a baseline that runs (--baselines "
                f"{','.join(names) or 'not given'}); found {name!r}"
            )
        accepts = BASELINES[name].accepts
        if accepts is not None and key not in accepts:
            raise ValueError(
                f"{flag}: expected an option of ir-sim's {BASELINES[name].behavior} behaviour, "
                f"one of {sorted(accepts)}; found {key!r}"
            )
        out[name][key] = parse_value(raw.strip())
    return out


def baseline_settings(
    names: Sequence[str], options: Mapping[str, Mapping[str, Any]], settings: IrsimSettings
) -> dict[str, IrsimSettings]:
    """Per baseline, the run's ``settings`` with its behaviour and options (the defaults
    updated with ``options[name]``)."""
    out = {}
    for name in names:
        b = BASELINES[name]
        chosen = {**b.options(settings), **options.get(name, {})}
        out[name] = dataclasses.replace(
            settings, behavior=chosen, behavior_name=b.behavior, behavior_module=b.module
        )
    return out


def check_registered(names: Sequence[str], kinematics: str) -> None:
    """Raise ``ValueError`` unless ir-sim has each baseline's behaviour for ``kinematics``
    (``diff`` or ``omni``), after importing its module. Imports ir-sim."""
    from irsim.lib.behavior import behavior_methods  # noqa: F401  (registers ir-sim's own)
    from irsim.lib.behavior.behavior_registry import behaviors_class_map, behaviors_map

    for name in names:
        b = BASELINES[name]
        if b.module is not None:
            importlib.import_module(b.module)
        key = (kinematics, b.behavior)
        if key not in behaviors_map and key not in behaviors_class_map:
            have = sorted(a for k, a in {*behaviors_map, *behaviors_class_map} if k == kinematics)
            raise ValueError(
                f"--baselines {name}: expected ir-sim's behaviour {b.behavior!r} for a "
                f"{kinematics} robot; found only {have}"
            )
