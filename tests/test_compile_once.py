"""Nothing compiles twice: every public call reaches each kernel with one type signature."""

from __future__ import annotations

import numpy as np

from vopf_runtime.escape import Escape
from vopf_runtime.policy import StepPolicy
from vopf_runtime.sensing import Sensor
from vopf_study import evaluate_batch, paper_figure2, path_objectives, simulate
from vopf_study.engine import index, kernel


def test_each_kernel_has_one_signature_whatever_the_options():
    s = paper_figure2()
    variants = [
        {},
        {"index": True},
        {"escape": True},
        {"escape": Escape(window=1.0)},
        {"sensor": Sensor.disc(1.0), "index": True},
        {"sensor": Sensor.lidar(beams=90, resolution=np.radians(2.0))},
        {
            "policy": StepPolicy.by_clearance(0.02, 0.1),
            "levels": [(0.05, 0.5, 1.0), (0.1, 0.6, 2.0)],
        },
    ]
    for kw in variants:
        # ints where floats are expected, lists and arrays, small and large max_steps
        simulate(s.start, s.goal, s.obstacles, 1, 1, 0.1, robot_radius=0, max_steps=10, **kw)
        r = simulate(
            (0.5, 1.0), (2, 1), np.array(s.obstacles), 0.5, 1.0, 0.1, robot_radius=0.2, **kw
        )
        evaluate_batch([[0.5, 1, 0.1]], s, robot_radius=0.2, margin=0.2, **kw)
        path_objectives(r.path, r.clearance, robot_radius=0.2, margin=0.2)
        frozen = np.array(s.obstacles)
        frozen.setflags(write=False)  # a read-only array is another numba type: copied
        params = np.array([[0.5, 1.0, 0.1]])
        params.setflags(write=False)
        simulate(s.start, s.goal, frozen, 0.5, 1.0, 0.1, **kw)
        evaluate_batch(params, s, robot_radius=0.2, margin=0.2, **kw)
        index.build_index(frozen, 2.0)
        index.build_index(np.array(s.obstacles) + 0.5, 2, subdivisions=4)  # an int reach
        index.cached_index(frozen, 2.0)
    for name in ("rollout", "evaluate_batch", "objectives"):
        sigs = getattr(kernel, name).signatures
        assert len(sigs) == 1, (name, sigs)
    for name in ("_buckets", "_cell_lists", "_nearest_lists", "_digest"):
        sigs = getattr(index, name).signatures
        assert len(sigs) == 1, (name, sigs)
