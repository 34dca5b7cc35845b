"""The shipped tables are made by the study files in studies/, and one command remakes them."""

from __future__ import annotations

from pathlib import Path

import pytest

import vopf_runtime
from vopf_study.runs.execute import run_study
from vopf_study.studies.config import load_study

STUDIES = Path(__file__).resolve().parents[1] / "studies"


@pytest.mark.parametrize(
    ("name", "study"),
    [
        ("paper", "paper_table.toml"),
        ("default", "barn_train.toml"),
        ("default-lidar", "barn_train_lidar.toml"),
    ],
)
def test_shipped_table_comes_from_its_study_file(name, study):
    table = vopf_runtime.shipped_table(name)
    spec = load_study(STUDIES / study)
    if table.generator.config_sha256 != spec.sha256():
        pytest.fail(
            f"the shipped {name} table was not made by studies/{study} as it stands; "
            f"rerun `vopf run studies/{study}` and copy its table.json"
        )
    assert table.diameters == (0.3, 0.4, 0.5, 0.6, 0.7, 0.8)
    for d in table.diameters:
        steps = [s.step_size for s in table.robot(d).steps]
        assert steps == pytest.approx([d / 2 * k / 10 for k in range(1, 11)])
        assert table.robot(d).safety_margin == pytest.approx(d / 2)


@pytest.mark.slow
def test_paper_table_reruns_to_the_same_content(tmp_path):
    spec = load_study(STUDIES / "paper_table.toml")
    info = run_study(spec, tmp_path / "run", study_text=(STUDIES / "paper_table.toml").read_text())
    rerun = vopf_runtime.load_table(info.path / "table.json")
    assert rerun.content_sha256 == vopf_runtime.paper_table().content_sha256


def test_unknown_shipped_table_is_a_table_error():
    with pytest.raises(
        vopf_runtime.TableError,
        match=r"expected one of \['default', 'default-lidar', 'paper'\]; found 'fancy'",
    ):
        vopf_runtime.shipped_table("fancy")
