"""Start coverage: every start the task can draw, checked against the references."""

from __future__ import annotations

import numpy as np
import pytest

from biped.core.robots import BUILTIN_ROBOT, get_robot
from biped.eval.start_coverage import stand_feasible, start_coverage
from biped.task.config import default_config
from reference.generate import generate_dataset


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    return generate_dataset(n_goals=3, seed=0, out_dir=tmp_path_factory.mktemp("cov"), progress=False,
                            robot=BUILTIN_ROBOT)


def test_stand_keyframe_is_held_by_contact_forces():
    s = stand_feasible(get_robot(BUILTIN_ROBOT))
    assert s["feasible"] and s["cop_margin_m"] > 0.01 and s["torque_ratio"] < 1.0


def test_cells_partition_the_reference_samples(dataset):
    cov = start_coverage(dataset, default_config(BUILTIN_ROBOT))
    cells = cov["cells"]
    assert len(cells) == 7 * 5 and cov["grid"] == [7, 5]
    walking = [c for c in cells if c["motion"] != "stand"]
    assert sum(c["reference_samples"] for c in walking) == dataset.n_samples  # each sample in one cell
    assert sum(c["feasible_samples"] for c in walking) == int(np.sum(dataset["feasible"]))
    assert all(c["feasible_samples"] <= c["reference_samples"] for c in walking)
    assert cov["covered_cells"] == 5 + sum(c["feasible_samples"] > 0 for c in walking)


def test_agent_mass_on_covered_cells(dataset):
    k = 35
    p = np.zeros(k)
    p[:5] = 0.1  # half on the stand row (always covered)
    cov0 = start_coverage(dataset, default_config(BUILTIN_ROBOT))
    empty = [i for i, c in enumerate(cov0["cells"]) if not c["covered"]]
    if not empty:
        pytest.skip("every cell is covered by this tiny dataset")
    p[empty] = 0.5 / len(empty)
    cov = start_coverage(dataset, default_config(BUILTIN_ROBOT), probabilities=p)
    assert cov["agent_mass_on_covered"] == pytest.approx(0.5)
    with pytest.raises(ValueError, match="35 finite"):
        start_coverage(dataset, default_config(BUILTIN_ROBOT), probabilities=np.ones(k))
