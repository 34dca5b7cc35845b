"""vopf_study: tune the virtual-obstacle potential field with NSGA-II.

Shehata & Schlattmann, "Potential field multi-objective optimization for robot
path planning using genetic algorithm". The force law is
:mod:`vopf_runtime.law`, compiled here with numba.
"""

from __future__ import annotations

from vopf_runtime import __version__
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
