"""Scale-out on Dask: a LocalCluster of two worker processes gives the in-process numbers."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

distributed = pytest.importorskip("distributed")  # the `dask` extra, in `dev` too

from vopf_runtime.escape import Escape  # noqa: E402
from vopf_study.optimize.distributed import using  # noqa: E402
from vopf_study.optimize.problem import Setting  # noqa: E402
from vopf_study.scenes.format import load_scenes, paper_figure2  # noqa: E402

STUDY = """
[study]
kind = "pareto"
name = "dask_identity"
seed = 3

[scene]
builtin = "paper-figure-2"

[pareto]
step_levels = 4

[nsga]
pop_size = 40
n_gen = 5

[table]
policy = "min-F"

[[robot]]
label = "d040"
robot_diameter = 0.4
margin_factor = 1.0
grid = false
"""


@pytest.fixture(scope="module")
def client():
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
        dashboard_address=None,
    ) as cluster, distributed.Client(cluster) as c:  # fmt: skip
        yield c


def test_chunked_evaluation_on_the_cluster_equals_in_process(client, barn_path):
    scenes = load_scenes(barn_path)[:5]
    setting = Setting(scenes, 0.2, 0.2, escape=Escape(), index=True, max_steps=600)
    rng = np.random.default_rng(0)
    params = np.column_stack(
        [rng.uniform(0.1, 1, 23), rng.uniform(0.02, 0.5, 23), np.full(23, 0.05)]
    )
    here = setting.evaluate(params)
    with using(client, chunk_rollouts=20) as evaluator:  # 4 candidates x 5 scenes per task
        there = setting.evaluate(params)
    assert evaluator.tasks == 6  # ceil(23 / 4)
    for name in ("d", "alphapath", "min_safe", "status", "moves", "length", "escapes", "turn"):
        np.testing.assert_array_equal(getattr(here, name), getattr(there, name))


def test_a_race_on_the_cluster_equals_the_race_in_process(client, barn_path):
    scenes = load_scenes(barn_path)[:40]

    def setting():  # a fresh one each: a race's rounds follow the failures it saw before
        return Setting(
            scenes, 0.2, 0.2, escape=Escape(), max_steps=300, failure_tolerance=0.2, racing=True
        )

    assert len(setting().rounds()) == 3
    rng = np.random.default_rng(1)
    params = np.column_stack(
        [rng.uniform(0.1, 1, 12), rng.uniform(0.02, 0.5, 12), np.full(12, 0.05)]
    )
    here = setting().race(params)
    with using(client) as evaluator:
        there = setting().race(params)
    assert evaluator.tasks >= 4  # two rounds at least, one chunk per worker each
    for name in ("d", "alphapath", "min_safe", "failed", "violation"):
        np.testing.assert_array_equal(getattr(here, name), getattr(there, name))
    assert np.any(here.violation > 0)  # some raced out


def test_vopf_run_on_a_local_cluster_gives_the_same_files(tmp_path):
    study = tmp_path / "s.toml"
    study.write_text(STUDY)

    def run(out, *extra):
        proc = subprocess.run(
            [sys.executable, "-m", "vopf_study.cli.main", "run", str(study), "--out", str(out), *extra],
            capture_output=True, text=True,
        )  # fmt: skip
        assert proc.returncode == 0, proc.stderr
        return out

    a = run(tmp_path / "here")
    b = run(tmp_path / "there", "--dask", "local:2")
    assert (a / "pareto.json").read_bytes() == (b / "pareto.json").read_bytes()
    for csv in sorted((a / "csv").iterdir()):
        assert csv.read_bytes() == (b / "csv" / csv.name).read_bytes()
    import json

    ta, tb = (json.loads((d / "table.json").read_text()) for d in (a, b))
    assert ta["content_sha256"] == tb["content_sha256"]


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        ("local:0", "--dask: expected local:N with N >= 1 workers; got 'local:0'"),
        ("udp://x", "--dask: expected local:N or a tcp:// scheduler address; got 'udp://x'"),
    ],
)
def test_bad_cluster_addresses_are_one_line(tmp_path, spec, message):
    study = tmp_path / "s.toml"
    study.write_text(STUDY)
    proc = subprocess.run(
        [sys.executable, "-m", "vopf_study.cli.main", "run", str(study), "--out", str(tmp_path / "o"),
         "--dask", spec],
        capture_output=True, text=True,
    )  # fmt: skip
    assert proc.returncode == 2
    assert message in proc.stderr and "Traceback" not in proc.stderr


def test_the_figure_2_scene_pickles_with_its_index():
    import pickle

    setting = Setting([paper_figure2()], 0.2, 0.2, index=True)
    setting.evaluate(np.array([[0.5, 1.0, 0.1]]))  # builds the index cache
    clone = pickle.loads(pickle.dumps(setting))
    np.testing.assert_array_equal(
        clone.evaluate(np.array([[0.5, 1.0, 0.1]])).d,
        setting.evaluate(np.array([[0.5, 1.0, 0.1]])).d,
    )
