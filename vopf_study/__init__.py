"""vopf_study: tune the virtual-obstacle potential field with NSGA-II.

Shehata & Schlattmann, "Potential field multi-objective optimization for robot
path planning using genetic algorithm". The force law is
:mod:`vopf_runtime.law`, compiled here with numba (:mod:`vopf_study.engine`).
The layers, bottom up: ``scenes``, ``engine``, ``optimize``, ``studies``,
``validation`` and ``deploy``, ``figures``, ``runs``, ``reports``, ``cli``
(docs/architecture.md).

The names below are imported on first use (PEP 562), so that ``import
vopf_study`` and ``vopf --help`` do not load numba.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from vopf_runtime import __version__

if TYPE_CHECKING:  # for type checkers and editors; at run time, __getattr__ below
    from vopf_study.engine.objectives import (
        SEC_3_2,
        SEC_3_4,
        ObjectiveSpec,
        PathObjectives,
        path_objectives,
    )
    from vopf_study.engine.rollout import (
        STATUS_NAMES,
        BatchResult,
        PackedScenes,
        Rollout,
        evaluate_batch,
        simulate,
    )
    from vopf_study.scenes.bundled import load_barn, load_bundled
    from vopf_study.scenes.format import (
        Scene,
        SceneError,
        load_scenes,
        paper_figure1,
        paper_figure2,
        save_scenes,
    )

_HOMES = {
    "vopf_study.engine.objectives": (
        "SEC_3_2", "SEC_3_4", "ObjectiveSpec", "PathObjectives", "path_objectives",
    ),
    "vopf_study.engine.rollout": (
        "STATUS_NAMES", "BatchResult", "PackedScenes", "Rollout", "evaluate_batch", "simulate",
    ),
    "vopf_study.scenes.bundled": ("load_barn", "load_bundled"),
    "vopf_study.scenes.format": (
        "Scene", "SceneError", "load_scenes", "paper_figure1", "paper_figure2", "save_scenes",
    ),
}  # fmt: skip
_HOME_OF = {name: module for module, names in _HOMES.items() for name in names}

__all__ = [
    "SEC_3_2",
    "SEC_3_4",
    "STATUS_NAMES",
    "BatchResult",
    "ObjectiveSpec",
    "PackedScenes",
    "PathObjectives",
    "Rollout",
    "Scene",
    "SceneError",
    "__version__",
    "evaluate_batch",
    "load_barn",
    "load_bundled",
    "load_scenes",
    "paper_figure1",
    "paper_figure2",
    "path_objectives",
    "save_scenes",
    "simulate",
]
assert set(__all__) == {"__version__", *_HOME_OF}, "vopf_study.__all__ and _HOMES disagree"


def __getattr__(name: str) -> Any:
    module = _HOME_OF.get(name)
    if module is None:
        raise AttributeError(f"module 'vopf_study' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value  # once: later lookups do not come back here
    return value


def __dir__() -> list[str]:
    return sorted([*globals(), *_HOME_OF])
