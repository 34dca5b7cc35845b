"""The shipped tables are made by the study files in studies/, and one command remakes them."""

from __future__ import annotations

from pathlib import Path

import pytest

import vopf_runtime
from vopf_study.runs.execute import run_study
from vopf_study.studies.config import load_study

STUDIES = Path(__file__).resolve().parents[1] / "studies"


@pytest.mark.parametrize(
    ("name", "study", "diameters"),
    [
        ("paper", "paper_table.toml", (0.3, 0.4, 0.5, 0.6, 0.7, 0.8)),
        ("default", "barn_train.toml", (0.3, 0.4, 0.5, 0.6, 0.7, 0.8)),
        ("default-lidar", "barn_train_lidar.toml", (0.3, 0.4, 0.5, 0.6, 0.7, 0.8)),
        ("default-unicycle", "barn_train_unicycle.toml", (0.4, 0.5)),
    ],
)
def test_shipped_table_comes_from_its_study_file(name, study, diameters):
    table = vopf_runtime.shipped_table(name)
    spec = load_study(STUDIES / study)
    if table.generator.config_sha256 != spec.sha256():
        pytest.fail(
            f"the shipped {name} table was not made by studies/{study} as it stands; "
            f"rerun `vopf run studies/{study}` and copy its table.json"
        )
    assert table.diameters == diameters
    for d in table.diameters:
        steps = [s.step_size for s in table.robot(d).steps]
        assert steps == pytest.approx([d / 2 * k / 10 for k in range(1, 11)])
        assert table.robot(d).safety_margin == pytest.approx(d / 2)


def test_the_unicycle_table_records_its_robot_model():
    table = vopf_runtime.shipped_table("default-unicycle")
    for d in table.diameters:
        entry = table.robot(d)
        assert entry.kinematics == vopf_runtime.Unicycle(2.0, 3.0, 2.0, 6.0, 0.1)
        assert (entry.margin, entry.keep) == (0.10, 0.10)
        assert entry.noise is not None and entry.noise.range_sigma == 0.02
    # a holonomic controller is refused the unicycle's entry, by name
    with pytest.raises(vopf_runtime.TableError, match=r"robots\[0\].*unicycle"):
        vopf_runtime.Controller(table, 0.2, kinematics="holonomic")


@pytest.mark.slow
def test_paper_table_reruns_to_the_same_content(tmp_path):
    """Rerun, the study gives the shipped table again: the same robots, step sizes and
    number of Pareto points per step, and at each step a choice of the same fitness F =
    d + alphapath (eq. 8) to 0.5 %, lam and eta to 5 %.

    Not bit for bit: numpy's vectorised arithmetic in pymoo's operators differs in the
    last bit between numpy releases, and NSGA-II carries the bits along (measured: the
    table made with an earlier numpy and a rerun with numpy 2.4.6 differ by at most
    0.08 % in F, 2.7 % in lam, 1.5 % in eta). In one environment a rerun is identical
    (tests/test_reproducible.py holds runs to their bits)."""
    spec = load_study(STUDIES / "paper_table.toml")
    info = run_study(spec, tmp_path / "run", study_text=(STUDIES / "paper_table.toml").read_text())
    rerun = vopf_runtime.load_table(info.path / "table.json")
    shipped = vopf_runtime.paper_table()
    assert rerun.diameters == shipped.diameters
    for d in shipped.diameters:
        for a, b in zip(rerun.robot(d).steps, shipped.robot(d).steps, strict=True):
            assert a.step_size == b.step_size and len(a.pareto) == len(b.pareto)
            assert a.d + a.alphapath == pytest.approx(b.d + b.alphapath, rel=5e-3)
            assert a.lam == pytest.approx(b.lam, rel=0.05)
            assert a.eta == pytest.approx(b.eta, rel=0.05)


def test_unknown_shipped_table_is_a_table_error():
    with pytest.raises(
        vopf_runtime.TableError,
        match=r"expected one of \['default', 'default-lidar', 'default-unicycle', 'paper'\]; found 'fancy'",
    ):
        vopf_runtime.shipped_table("fancy")
