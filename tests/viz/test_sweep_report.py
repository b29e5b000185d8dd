"""``biped analyze --compare SWEEP``: the methods of a sweep folder across seeds, from hand-made trials."""

import csv
import json

import pytest

from biped.apps.cli import main
from biped.viz.sweep_report import few_seeds_caveat


def _compare(*args: str) -> int:
    """``biped analyze --compare ARGS`` with few bootstrap resamples: these tests check points, not widths."""
    return main(["analyze", "--compare", *args, "--reps", "100"])


def _trial(folder, returns, falls, vx_err, walk_at=None, extra=None):
    """A hand-made trial; ``extra`` maps more metrics.csv columns to their values per row."""
    folder.mkdir(parents=True)
    extra = extra or {}
    cols = ["iteration", "samples", "wall_time", "episode/length", "episode/return", "reward/contact_phase",
            "episode/vx_abs_err", "episode/vy_abs_err", "episode/wz_abs_err", *extra]
    with (folder / "metrics.csv").open("w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(cols)
        for i, ret in enumerate(returns, start=1):
            walking = walk_at is not None and i >= walk_at
            writer.writerow([i, i * 1000, i * 2.0, 600 if walking else 100, ret, 0.9 if walking else 0.5, 0.1, 0.1,
                             0.05, *(v[i - 1] for v in extra.values())])
    (folder / "eval-omni").mkdir()
    (folder / "eval-omni" / "metrics.json").write_text(json.dumps(
        {"falls": falls, "episodes": 10, "vx_abs_err": vx_err, "vy_abs_err": 0.2, "wz_abs_err": 0.1}))


def test_a_sweep_folder_is_compared_across_seeds(tmp_path, capsys):
    sweep = tmp_path / "sweep"
    trials = {"a-s0": ("a", [1.0] * 10, 0, 0.1, 3), "a-s1": ("a", [3.0] * 10, 2, 0.3, 5),
              "b-s0": ("b", [5.0] * 10, 10, 0.5, None), "b-s1": ("b", [7.0] * 10, 10, 0.7, None),
              "b-s2": ("b", [9.0] * 10, 10, 0.9, None)}
    for name, (_, returns, falls, vx, walk) in trials.items():
        _trial(sweep / name, returns, falls, vx, walk)
    status = {"name": "toy", "evaluate": {"scenario": "omni", "steps": 100},
              "trials": {n: {"method": t[0], "state": "done"} for n, t in trials.items()}}
    status["trials"]["c-s0"] = {"method": "c", "state": "resume"}  # not finished: left out
    (sweep / "sweep.json").write_text(json.dumps(status))
    assert _compare(str(sweep), "--out", str(tmp_path / "cmp")) == 0
    assert "compared 2 methods across seeds" in capsys.readouterr().out
    result = json.loads((tmp_path / "cmp" / "compare.json").read_text())
    assert result["methods"] == {"a": 2, "b": 3}
    iqm = result["iqm"]
    assert iqm["return"]["a"][0] == pytest.approx(2.0) and iqm["return"]["b"][0] == pytest.approx(7.0)
    assert iqm["falls_per_episode"]["b"][0] == pytest.approx(1.0)
    # 5-row means of the contact phase pass 0.8 with 4 walking rows of 5 (0.9 · 4 + 0.5 = 4.1 ≥ 4): a-s0 walks
    # from row 3, so at row 6 (6,000 samples), a-s1 from row 5, at row 8; the IQM of two is their mean.
    # b never walks and is censored at its budget, 10,000 samples.
    assert iqm["samples_to_walk"]["a"][0] == pytest.approx(7_000.0)
    assert iqm["samples_to_walk"]["b"][0] == pytest.approx(10_000.0)
    poi = result["probability_of_improvement"]
    assert poi["return"]["b > a"][0] == pytest.approx(1.0) and poi["falls_per_episode"]["a > b"][0] == 1.0
    md = (tmp_path / "cmp" / "compare.md").read_text()
    assert "| a | 2 | 2 |" in md and "| b | 3 | 0 |" in md and "P(row better than column)" in md
    for name in ("sweep_curves_samples.png", "sweep_curves_wall_time.png"):
        assert (tmp_path / "cmp" / name).stat().st_size > 1000


def test_several_sweeps_pool_their_methods_and_must_evaluate_alike(tmp_path, capsys):
    for sweep, trials in (("main", {"a-s0": ("a", 1.0, 0), "a-s1": ("a", 3.0, 2)}),
                          ("extra", {"b-s0": ("b", 5.0, 10), "a-s2": ("a", 5.0, 4)})):
        for name, (_, ret, falls) in trials.items():
            _trial(tmp_path / sweep / name, [ret] * 10, falls, 0.1)
        (tmp_path / sweep / "sweep.json").write_text(json.dumps(
            {"name": sweep, "evaluate": {"scenario": "omni", "steps": 100},
             "trials": {n: {"method": t[0], "state": "done"} for n, t in trials.items()}}))
    out = tmp_path / "cmp"
    assert _compare(str(tmp_path / "main"), str(tmp_path / "extra"), "--out", str(out)) == 0
    result = json.loads((out / "compare.json").read_text())
    assert result["sweep"] == "main + extra" and result["methods"] == {"a": 3, "b": 1}
    assert result["iqm"]["return"]["a"][0] == pytest.approx(3.0)  # 1, 3 and 5: seeds from both sweeps
    # a trial given twice, sweeps evaluated differently, or a run folder among sweeps: one line each
    assert _compare(str(tmp_path / "main"), str(tmp_path / "main")) == 2
    assert "trial a-s0 is in" in capsys.readouterr().err
    status = json.loads((tmp_path / "extra" / "sweep.json").read_text())
    elsewhere = {**status, "evaluate": {"scenario": "straight", "steps": 100}}
    (tmp_path / "extra" / "sweep.json").write_text(json.dumps(elsewhere))
    assert _compare(str(tmp_path / "main"), str(tmp_path / "extra")) == 2
    assert "compare sweeps evaluated alike" in capsys.readouterr().err
    assert _compare(str(tmp_path / "main"), str(tmp_path / "main" / "a-s0")) == 2
    assert "is not a sweep folder" in capsys.readouterr().err


def test_methods_keeps_only_those_in_their_order_and_a_name_without_trials_is_one_line(tmp_path, capsys):
    trials = {"a-s0": ("a", 1.0, 0), "a-s1": ("a", 3.0, 2), "b-s0": ("b", 5.0, 10), "c-s0": ("c", 7.0, 4),
              "c-s1": ("c", 9.0, 6)}
    for name, (_, ret, falls) in trials.items():
        _trial(tmp_path / "s" / name, [ret] * 10, falls, 0.1)
    (tmp_path / "s" / "sweep.json").write_text(json.dumps(
        {"name": "s", "evaluate": {"scenario": "omni", "steps": 100},
         "trials": {n: {"method": t[0], "state": "done"} for n, t in trials.items()}}))
    out = tmp_path / "cmp"
    assert _compare(str(tmp_path / "s"), "--methods", "c", "a", "--out", str(out)) == 0
    result = json.loads((out / "compare.json").read_text())
    assert list(result["methods"]) == ["c", "a"] and set(result["scores"]) == {"c", "a"}
    assert set(result["probability_of_improvement"]["return"]) == {"c > a", "a > c"}
    assert result["probability_of_improvement"]["return"]["c > a"][0] == 1.0
    md = (out / "compare.md").read_text()
    assert md.index("| c | 2 |") < md.index("| a | 2 |") and "| b |" not in md
    for bad in (["x"], ["a", "a"]):
        assert _compare(str(tmp_path / "s"), "--methods", *bad) == 2
        err = capsys.readouterr().err
        assert "must be named once and have a finished trial" in err and "have a, b, c" in err
        assert err.count("\n") == 1
    assert main(["analyze", "--compare", str(tmp_path / "s" / "a-s0"), "--methods", "a"]) == 2
    assert "--methods picks methods of sweep folders" in capsys.readouterr().err


def test_the_start_agents_distribution_is_reported_where_every_run_has_one(tmp_path):
    def agent(effective):  # rows 1-10: exp H(p) = effective + row; the last 5 rows' mean is effective + 8
        return {"init_state/effective_candidates": [effective + i for i in range(1, 11)],
                "init_state/max_prob": [0.5] * 5 + [0.2] * 5, "init_state/min_prob": [0.01] * 10}

    trials = {"m-s0": ("m", agent(1.0)), "m-s1": ("m", agent(3.0)), "f-s0": ("f", agent(10.0)), "p-s0": ("p", None)}
    for name, (_, extra) in trials.items():
        _trial(tmp_path / "s" / name, [1.0] * 10, 0, 0.1, extra=extra)
    (tmp_path / "s" / "sweep.json").write_text(json.dumps(
        {"name": "s", "evaluate": {"scenario": "omni", "steps": 100},
         "trials": {n: {"method": t[0], "state": "done"} for n, t in trials.items()}}))
    assert _compare(str(tmp_path / "s"), "--methods", "m", "f", "--out", str(tmp_path / "mf")) == 0
    result = json.loads((tmp_path / "mf" / "compare.json").read_text())
    assert result["iqm"]["init_state/effective_candidates"]["m"][0] == pytest.approx(10.0)  # (1 + 8 + 3 + 8) / 2
    assert result["iqm"]["init_state/effective_candidates"]["f"][0] == pytest.approx(18.0)
    assert result["iqm"]["init_state/max_prob"]["m"][0] == pytest.approx(0.2)
    assert result["probability_of_improvement"]["init_state/effective_candidates"]["f > m"][0] == 1.0
    md = (tmp_path / "mf" / "compare.md").read_text()
    assert "## The initial-state agent at the end of training" in md and "largest start probability" in md
    # a method without the agent (ppo): no such table, and nothing called undefined
    assert _compare(str(tmp_path / "s"), "--out", str(tmp_path / "all")) == 0
    result = json.loads((tmp_path / "all" / "compare.json").read_text())
    assert "init_state/max_prob" not in result["iqm"] and result["undefined"] == []
    assert "initial-state agent" not in (tmp_path / "all" / "compare.md").read_text()


def test_not_a_sweep_folder_or_nothing_finished_is_one_line(tmp_path, capsys):
    (tmp_path / "s").mkdir()
    (tmp_path / "s" / "sweep.json").write_text(json.dumps({"name": "x", "evaluate": {"scenario": "omni", "steps": 100},
                                                           "trials": {"a-s0": {"method": "a", "state": "new"}}}))
    assert _compare(str(tmp_path / "s")) == 2
    err = capsys.readouterr().err
    assert "no trial has finished its training and evaluation yet" in err and err.count("\n") == 1


def _stress(folder, falls, episodes=10, conditions=("nominal", "push_150")):
    (folder / "eval-omni" / "stress").mkdir(parents=True)
    rows = [{"name": c, "falls": f} for c, f in zip(conditions, falls, strict=True)]
    (folder / "eval-omni" / "stress" / "metrics.json").write_text(json.dumps(
        {"schema": "biped-stress/1", "episodes": episodes, "conditions": rows}))


def test_a_sweep_with_a_stress_test_compares_falls_under_each_condition(tmp_path, capsys):
    sweep = tmp_path / "sweep"
    # push_150 falls per robot: a 0.1 and 0.3 (IQM of two: their mean, 0.2); b 2.0 and 4.0 (3.0)
    trials = {"a-s0": ("a", 1), "a-s1": ("a", 3), "b-s0": ("b", 20), "b-s1": ("b", 40)}
    for name, (_, pushed) in trials.items():
        _trial(sweep / name, [1.0] * 10, 0, 0.1)
        _stress(sweep / name, (0, pushed))
    status = {"name": "toy", "evaluate": {"scenario": "omni", "episodes": 10, "steps": 100, "stress": ["push_150"]},
              "trials": {n: {"method": t[0], "state": "done"} for n, t in trials.items()}}
    (sweep / "sweep.json").write_text(json.dumps(status))
    assert _compare(str(sweep), "--out", str(tmp_path / "cmp")) == 0
    result = json.loads((tmp_path / "cmp" / "compare.json").read_text())
    assert result["iqm"]["stress/push_150"]["a"][0] == pytest.approx(0.2)
    assert result["iqm"]["stress/push_150"]["b"][0] == pytest.approx(3.0)
    assert result["probability_of_improvement"]["stress/push_150"]["a > b"][0] == 1.0
    md = (tmp_path / "cmp" / "compare.md").read_text()
    assert "## Under perturbation: `biped stress`, 10 robots × 100 steps" in md and "push_150: falls per robot" in md
    # a trial whose stress test lacks a condition the sweep asked for: one line naming its file
    status["evaluate"]["stress"] = ["push_150", "kp_0.8"]
    (sweep / "sweep.json").write_text(json.dumps(status))
    capsys.readouterr()
    assert _compare(str(sweep), "--out", str(tmp_path / "cmp")) == 2
    err = capsys.readouterr().err
    assert "stress/metrics.json: the stress test has no condition 'kp_0.8'" in err and err.count("\n") == 1
    status["evaluate"]["stress"] = ["push_150"]
    (sweep / "sweep.json").write_text(json.dumps(status))
    broken = sweep / "a-s0" / "eval-omni" / "stress" / "metrics.json"
    broken.write_text(json.dumps({**json.loads(broken.read_text()), "episodes": "ten"}))
    assert _compare(str(sweep), "--out", str(tmp_path / "cmp")) == 2
    err = capsys.readouterr().err
    assert "a-s0/eval-omni/stress/metrics.json: a condition without a number of falls" in err


def test_the_per_second_view_reads_every_run_at_the_shortest_runs_wall_time(tmp_path):
    sweep = tmp_path / "sweep"
    # wall time 2 s a row: a-s* run 10 rows (20 s), b-s0 5 rows (10 s), so every run is read at 10 s
    _trial(sweep / "a-s0", [float(i) for i in range(1, 11)], 0, 0.1)
    _trial(sweep / "a-s1", [float(i) for i in range(3, 13)], 0, 0.1)
    _trial(sweep / "b-s0", [1.0] * 5, 0, 0.1)
    (sweep / "sweep.json").write_text(json.dumps(
        {"name": "toy", "evaluate": {"scenario": "omni", "steps": 100},
         "trials": {n: {"method": n[0], "state": "done"} for n in ("a-s0", "a-s1", "b-s0")}}))
    assert _compare(str(sweep), "--out", str(tmp_path / "cmp")) == 0
    result = json.loads((tmp_path / "cmp" / "compare.json").read_text())
    assert result["equal_time_s"] == pytest.approx(10.0)
    a0, a1 = result["scores"]["a"]
    # a-s0's 5 rows by 10 s hold returns 1..5 (mean 3), a-s1's 3..7 (mean 5); 5,000 samples each
    assert (a0["return_at_time"], a1["return_at_time"]) == (pytest.approx(3.0), pytest.approx(5.0))
    assert a0["samples_at_time"] == 5000.0 and a0["train_v_err_at_time"] == pytest.approx(0.2)
    assert a0["train_wz_err_at_time"] == pytest.approx(0.05)  # m/s and rad/s are not summed
    assert a0["return"] == pytest.approx(8.0)  # the per-sample view: the last 5 of its 10 rows, 6..10
    assert result["iqm"]["return_at_time"]["a"][0] == pytest.approx(4.0)
    assert "## At equal training time, 0.2 min (the per-second view)" in (tmp_path / "cmp" / "compare.md").read_text()
    # b-s1 ends first, at 4 s, before any of its episodes ended: the returns at equal time are left out, said so
    _trial(sweep / "b-s1", [float("nan"), float("nan")], 0, 0.1)
    status = json.loads((sweep / "sweep.json").read_text())
    status["trials"]["b-s1"] = {"method": "b", "state": "done"}
    (sweep / "sweep.json").write_text(json.dumps(status))
    assert _compare(str(sweep), "--out", str(tmp_path / "cmp")) == 0
    result = json.loads((tmp_path / "cmp" / "compare.json").read_text())
    assert result["equal_time_s"] == pytest.approx(4.0) and "return_at_time" not in result["iqm"]
    assert set(result["undefined"]) == {"return_at_time", "return"}
    assert "Not defined for every run, so left out: " in (tmp_path / "cmp" / "compare.md").read_text()


def test_each_scenario_of_evaluate_also_gets_its_table_and_labels_name_the_evaluation(tmp_path, capsys):
    sweep = tmp_path / "sweep"
    # `training` falls per robot: a 1 and 3 of 10 (IQM of two: their mean, 0.2), b 10 of 10 (1.0)
    trials = {"a-s0": ("a", 1), "a-s1": ("a", 3), "b-s0": ("b", 10), "b-s1": ("b", 10)}
    for name, (_, falls) in trials.items():
        _trial(sweep / name, [1.0] * 10, 0, 0.1)
        (sweep / name / "eval-training").mkdir()
        (sweep / name / "eval-training" / "metrics.json").write_text(json.dumps(
            {"falls": falls, "episodes": 10, "vx_abs_err": 0.05, "vy_abs_err": 0.2, "wz_abs_err": 0.1}))
    status = {"name": "toy", "evaluate": {"scenario": "omni", "episodes": 10, "steps": 900, "also": ["training"]},
              "trials": {n: {"method": t[0], "state": "done"} for n, t in trials.items()}}
    (sweep / "sweep.json").write_text(json.dumps(status))
    # a report that is a link to a file elsewhere is replaced, not written through
    outside = tmp_path / "outside.md"
    outside.write_text("keep me\n")
    (tmp_path / "cmp").mkdir()
    (tmp_path / "cmp" / "compare.md").symlink_to(outside)
    assert _compare(str(sweep), "--out", str(tmp_path / "cmp")) == 0
    assert outside.read_text() == "keep me\n" and not (tmp_path / "cmp" / "compare.md").is_symlink()
    result = json.loads((tmp_path / "cmp" / "compare.json").read_text())
    assert result["iqm"]["also/training/falls_per_episode"]["a"][0] == pytest.approx(0.2)
    assert result["iqm"]["also/training/falls_per_episode"]["b"][0] == pytest.approx(1.0)
    assert result["probability_of_improvement"]["also/training/falls_per_episode"]["a > b"][0] == 1.0
    md = (tmp_path / "cmp" / "compare.md").read_text()
    assert "## On `training`, 10 robots × 900 steps" in md and "training falls per robot (900 steps)" in md
    assert "omni falls per robot (900 steps)" in md and "(1,800 steps)" not in md
    # a trial whose extra evaluation has not run yet is not finished; a sweep.json without steps is one line
    (sweep / "b-s1" / "eval-training" / "metrics.json").unlink()
    assert _compare(str(sweep), "--out", str(tmp_path / "cmp")) == 0
    assert json.loads((tmp_path / "cmp" / "compare.json").read_text())["methods"] == {"a": 2, "b": 1}
    (sweep / "sweep.json").write_text(json.dumps({**status, "evaluate": {"scenario": "omni"}}))
    capsys.readouterr()
    assert _compare(str(sweep), "--out", str(tmp_path / "cmp")) == 2
    err = capsys.readouterr().err
    assert "sweep.json: 'evaluate' must hold a scenario, its steps" in err and err.count("\n") == 1


def test_a_comparison_of_single_runs_says_its_statistics_describe_only_those_runs(tmp_path):
    sweep = tmp_path / "sweep"
    _trial(sweep / "a-s0", [1.0] * 10, 0, 0.1)
    _trial(sweep / "b-s0", [2.0] * 10, 3, 0.2)
    (sweep / "sweep.json").write_text(json.dumps(
        {"name": "toy", "evaluate": {"scenario": "omni", "steps": 100},
         "trials": {n: {"method": n[0], "state": "done"} for n in ("a-s0", "b-s0")}}))
    assert _compare(str(sweep), "--out", str(tmp_path / "cmp")) == 0
    md = (tmp_path / "cmp" / "compare.md").read_text()
    assert "**Few seeds**: a (n = 1), b (n = 1)" in md and "describe these runs, not the method" in md
    assert few_seeds_caveat({"a": 3, "b": 5}) == []


def test_the_policys_spread_is_read_at_the_row_where_each_run_first_walked(tmp_path):
    sweep = tmp_path / "sweep"
    spread = {"policy/std": [0.1 * i for i in range(1, 11)], "policy/entropy": [-float(i) for i in range(1, 11)]}
    _trial(sweep / "a-s0", [1.0] * 10, 0, 0.1, walk_at=3, extra=spread)   # walks at row 6 (6,000 samples, 12 s)
    _trial(sweep / "b-s0", [1.0] * 10, 0, 0.1, walk_at=None, extra=spread)  # never walks
    (sweep / "sweep.json").write_text(json.dumps({"name": "toy", "evaluate": {"scenario": "omni", "steps": 100},
                                                  "trials": {n: {"method": n[0], "state": "done"}
                                                             for n in ("a-s0", "b-s0")}}))
    assert _compare(str(sweep), "--out", str(tmp_path / "cmp")) == 0
    walks = json.loads((tmp_path / "cmp" / "compare.json").read_text())["walks"]
    assert walks["a"]["a-s0"] == {"samples_to_walk": 6000.0, "time_to_walk_s": 12.0,
                                  "policy/std@walk": pytest.approx(0.6), "policy/entropy@walk": -6.0}
    md = (tmp_path / "cmp" / "compare.md").read_text()
    assert "| a | a-s0 | 0.006 | 0.2 | 0.6 | -6 |" in md and "| b | b-s0 | – | – | – | – |" in md
