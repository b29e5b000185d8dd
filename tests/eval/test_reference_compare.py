"""The two reference paths side by side (``biped reference --compare``)."""

from __future__ import annotations

import pytest

from biped.core.robots import BUILTIN_ROBOT, get_robot
from biped.eval.reference_compare import compare_optimizers


def test_compare_one_plan_both_optimizers():
    r = compare_optimizers(1, seed=0, robot=get_robot(BUILTIN_ROBOT))
    assert r["plans"] == 1
    for name in ("lipm", "centroidal"):
        e = r[name]
        assert e["walks"] + e["failed"] == 1
        if e["walks"]:
            assert 0.9 <= e["zmp_inside"] <= 1.0 and 0.0 <= e["contact_feasible"] <= 1.0
            assert e["route"]["pd_ff"]["survived_s_mean"] >= e["route"]["pd"]["survived_s_mean"]
    assert r["centroidal"]["optimisation_s_mean"] > 0.0


@pytest.mark.parametrize("bad", [0, -3, 1.5, True])
def test_bad_plan_count_is_refused(bad):
    with pytest.raises(ValueError, match="n_plans"):
        compare_optimizers(bad, robot=get_robot(BUILTIN_ROBOT))
