"""``biped tune``: the tune file checked, every method given the same trials, a stopped trial finished with its
own parameters, and a real two-trial tuning of tiny runs end to end."""

import json

import pytest

from biped.apps.cli import main
from biped.apps.tune import run_tune
from biped.apps.tune_plan import read_tune

pytest.importorskip("optuna")

TINY = """
name = "tiny"
steps = 64
seeds = [5]
trials = 2
envs = 4
cpus_per_trial = 1
objective = "falls_per_episode"
task = {episode_steps = 12, reference_dataset = "none"}

[evaluate]
scenario = "straight"
episodes = 2
steps = 20

[methods.ppo]
algo = "ppo"
learner = {num_steps = 8, epochs = 1, num_minibatches = 1}
[methods.ppo.space]
"learner.learning_rate" = {low = 1e-4, high = 1e-3, log = true}
"learner.epochs" = {low = 1, high = 2}
"""


def _write(tmp_path, text):
    path = tmp_path / "tune.toml"
    path.write_text(text)
    return path


def test_the_plan_places_each_parameter_and_checks_every_bound(tmp_path):
    plan = read_tune(_write(tmp_path, TINY))
    method = plan.methods[0]
    assert [p.name for p in method.space] == ["learner.learning_rate", "learner.epochs"]
    assert type(method.space[1].distribution()).__name__ == "IntDistribution"
    trial = plan.run_trial(method, 3, 5, {"learner.learning_rate": 5e-4, "learner.epochs": 2})
    assert trial.name == "ppo-t3-s5" and trial.settings.seed == 5 and trial.settings.num_envs == 4
    assert trial.settings.learner["learning_rate"] == 5e-4 and trial.settings.learner["epochs"] == 2
    assert trial.settings.learner["num_steps"] == 8 and trial.settings.task["episode_steps"] == 12
    assert not plan.maximize  # fewer falls are better
    for bad, words in [(TINY.replace("trials = 2", "trials = 0"), "trials must be an integer >= 1"),
                       (TINY.replace('"falls_per_episode"', '"luck"'), "objective must be one of"),
                       (TINY.replace("low = 1, high = 2", "low = 2, high = 1"), "needs finite low < high"),
                       (TINY.replace("low = 1, high = 2", "low = 0, high = 2000000"), "at its low bounds"),
                       (TINY.replace('"learner.epochs"', '"epochs"'), "must be learner.KEY"),
                       (TINY.replace("[methods.ppo]", "[methods.'../x']"), "letters, digits"),
                       ("bogus = 1\n" + TINY, "unknown key 'bogus'"),
                       (TINY.replace("[evaluate]", "[evaluate]\nalso = ['omni']"), "evaluate: unknown key 'also'"),
                       (TINY.replace("[evaluate]", "[evaluate]\nseed = -2"), "evaluate.seed must be an integer >= 0"),
                       (TINY.replace("[evaluate]", "[evaluate]\nstress = ['push_150']"), "unknown key 'stress'")]:
        with pytest.raises(ValueError, match=words) as err:
            read_tune(_write(tmp_path, bad))
        assert "\n" not in str(err.value)


def _fake(values):
    """An executor that writes a finished, evaluated run whose falls are values[name] (or stops it, for None)."""
    calls = []

    def execute(name, commands, run_dir, cpus, evaluate):
        from pathlib import Path

        calls.append(name)
        falls = values.get(name, 1)
        if falls is None:
            return {"name": name, "rc": 0, "interrupted": True}
        run = Path(run_dir)
        (run / evaluate.folder).mkdir(parents=True, exist_ok=True)
        header = "iteration,samples,wall_time,perf/samples_per_s,episode/return,episode/length,reward/contact_phase"
        rows = "".join(f"{i},{64 * i},{i},64,1,10,0.5\n" for i in range(1, 6))
        (run / "metrics.csv").write_text(header + "\n" + rows)
        (run / evaluate.folder / "metrics.json").write_text(json.dumps(
            {"falls": falls, "episodes": 2, "vx_abs_err": 0.1, "vy_abs_err": 0.1, "wz_abs_err": 0.1}))
        return {"name": name, "rc": 0}

    return execute, calls


def test_methods_take_turns_and_a_stopped_trial_is_finished_with_its_own_parameters(tmp_path):
    clppo = TINY[TINY.index("[methods.ppo]"):].replace("methods.ppo", "methods.clppo").replace('"ppo"', '"clppo"')
    plan = read_tune(_write(tmp_path, TINY.replace("trials = 2", "trials = 3") + clppo))
    out = tmp_path / "out"
    execute, calls = _fake({"clppo-t1-s5": None})  # clppo's second trial is stopped halfway
    status = run_tune(plan, out, execute)
    assert calls == ["ppo-t0-s5", "clppo-t0-s5", "ppo-t1-s5", "clppo-t1-s5"]
    assert {m: s["complete"] for m, s in status["methods"].items()} == {"ppo": 2, "clppo": 1}
    stopped = status["methods"]["clppo"]["trials"][1]
    assert stopped["state"] == "RUNNING"
    execute, calls = _fake({"ppo-t2-s5": 0})
    status = run_tune(plan, out, execute)
    assert calls == ["clppo-t1-s5", "ppo-t2-s5", "clppo-t2-s5"]  # a new process: the stopped one first
    again = status["methods"]["clppo"]["trials"][1]
    assert again["state"] == "COMPLETE" and again["params"] == stopped["params"]
    assert status["methods"]["ppo"]["best"]["number"] == 2 and status["methods"]["ppo"]["best"]["value"] == 0.0
    assert json.loads((out / "tune.json").read_text())["methods"]["clppo"]["complete"] == 3


def test_a_tiny_tuning_trains_evaluates_and_lists(tmp_path, capsys):
    path, out = _write(tmp_path, TINY), tmp_path / "out"
    assert main(["tune", str(path), "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "ppo: 2 of 2 trials; best falls_per_episode" in printed
    status = json.loads((out / "tune.json").read_text())
    trials = status["methods"]["ppo"]["trials"]
    assert [t["state"] for t in trials] == ["COMPLETE", "COMPLETE"]
    for t in trials:
        run = out / "ppo" / f"t{t['number']}-s5"
        config = json.loads((run / "config.json").read_text())
        assert config["learner"]["learning_rate"] == pytest.approx(t["params"]["learner.learning_rate"])
        assert json.loads((run / "eval-straight" / "metrics.json").read_text())["episodes"] == 2
    assert main(["tune", str(path), "--out", str(out), "--list"]) == 0
    assert "ppo: 2 of 2 trials" in capsys.readouterr().out
    from biped.apps.tuned import tuned_overrides

    assert status["methods"]["ppo"]["fixed"] == {"learner": {"num_steps": 8, "epochs": 1, "num_minibatches": 1},
                                                 "parts": {}}
    learner = tuned_overrides(out / "tune.json", "ppo")["learner"]  # what a comparison trains with: both
    assert learner["num_steps"] == 8 and learner["learning_rate"] == status["methods"]["ppo"]["best"]["params"][
        "learner.learning_rate"]


def test_falls_then_tracking_lets_falls_decide_and_tracking_break_their_ties(tmp_path):
    from biped.apps.tune_plan import TRACKING_WEIGHT, objective_value

    calm = {"falls_per_episode": 0.0, "vx_abs_err": 0.10, "vy_abs_err": 0.12, "wz_abs_err": 0.08}
    sloppy = {**calm, "vx_abs_err": 0.20}
    fell_once = {**calm, "falls_per_episode": 1 / 32}
    assert objective_value("falls_then_tracking", calm) == pytest.approx(TRACKING_WEIGHT * 0.30)
    assert objective_value("falls_then_tracking", calm) < objective_value("falls_then_tracking", sloppy)
    assert objective_value("falls_then_tracking", sloppy) < objective_value("falls_then_tracking", fell_once)
    assert objective_value("falls_per_episode", sloppy) == 0.0
    plan = read_tune(_write(tmp_path, TINY.replace('"falls_per_episode"', '"falls_then_tracking"')))
    assert not plan.maximize


def test_a_restarted_tune_asks_new_parameters_as_an_uninterrupted_one_does(tmp_path):
    plan = read_tune(_write(tmp_path, TINY.replace("trials = 2", "trials = 3")))
    execute, _ = _fake({})
    straight = run_tune(plan, tmp_path / "straight", execute)["methods"]["ppo"]["trials"]
    # the same tune, its process stopped after each trial (a new session each time)
    for stop_after in range(1, 4):
        one = read_tune(_write(tmp_path, TINY.replace("trials = 2", f"trials = {stop_after}")))
        restarted = run_tune(one, tmp_path / "restarted", execute)["methods"]["ppo"]["trials"]
    params = [t["params"] for t in restarted]
    assert len({json.dumps(p, sort_keys=True) for p in params}) == 3  # the old sampler asked trial 0's again
    assert params == [t["params"] for t in straight]


def test_a_collected_tuning_goes_on_elsewhere_as_it_would_have_here(tmp_path, capsys):
    import shutil

    execute, _ = _fake({})
    three = read_tune(_write(tmp_path, TINY.replace("trials = 2", "trials = 3")))
    straight = run_tune(three, tmp_path / "straight", execute)["methods"]["ppo"]["trials"]
    path = _write(tmp_path, TINY)  # this machine stops after two trials
    run_tune(read_tune(path), tmp_path / "here", execute)
    with open(tmp_path / "here" / "ppo" / "study.log", "a") as journal:
        journal.write('{"op_code": 5, "worker_id": "cut off mid-wri')  # a line being written as it is read
    kept = tmp_path / "kept"
    assert main(["tune", str(path), "--out", str(tmp_path / "here"), "--collect", str(kept)]) == 0
    assert "kept: 2 evaluated runs (ppo-t0-s5, ppo-t1-s5)" in capsys.readouterr().out.replace(str(tmp_path) + "/", "")
    assert sorted(p.name for p in (kept / "ppo").iterdir()) == ["study.log", "t0-s5", "t1-s5"]
    assert (kept / "ppo" / "study.log").read_text().endswith("}\n")
    assert sorted(p.name for p in (kept / "ppo" / "t1-s5").iterdir()) == ["eval-straight", "metrics.csv"]
    assert json.loads((kept / "tune.json").read_text())["methods"]["ppo"]["complete"] == 2
    shutil.copytree(kept, tmp_path / "there")  # another machine: `cp -r DEST/. OUT/`, the same command
    elsewhere = run_tune(three, tmp_path / "there", execute)["methods"]["ppo"]["trials"]
    assert [t["params"] for t in elsewhere] == [t["params"] for t in straight]
    assert main(["tune", str(path), "--out", str(tmp_path / "nowhere"), "--collect", str(kept)]) == 2
    assert main(["tune", str(path), "--out", str(kept), "--collect", str(kept)]) == 2
    assert main(["tune", str(path), "--out", str(kept), "--collect", str(kept / "tune.json")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 3 and "a file is there, not a folder" in err
