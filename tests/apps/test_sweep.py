"""``biped sweep``: the sweep file checked, a two-trial sweep on a local Ray instance that resumes and skips."""

import json
import sys
from pathlib import Path

import pytest

from biped.apps.cli import main
from biped.apps.sweep import run_sweep, select_trials, trial_commands, trial_state
from biped.apps.sweep_plan import read_sweep

ROOT = Path(__file__).resolve().parents[2]

TINY = """
name = "tiny"
steps = 64
seeds = [0, 1]
envs = 4
cpus_per_trial = 1

[evaluate]
scenario = "straight"
episodes = 2
steps = 20

[[grid]]
algos = ["ppo"]
task = {episode_steps = 12, reference_dataset = "none"}
learner = {num_steps = 8, epochs = 1, num_minibatches = 1}
"""


def _write(tmp_path, text, name="sweep.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_the_plan_orders_trials_seed_by_seed_and_sizes_them(tmp_path):
    plan = read_sweep(_write(tmp_path, TINY.replace('algos = ["ppo"]', 'algos = ["ppo", "ours"]')
                             .replace("learner = {num_steps = 8, epochs = 1, num_minibatches = 1}", "")
                             + '\n[[grid]]\nalgos = ["ours"]\nablations = {no_replay = true}\n'))
    assert [t.name for t in plan.trials] == ["ppo-s0", "ours-s0", "ours-no-replay-s0", "ppo-s1", "ours-s1",
                                             "ours-no-replay-s1"]
    assert plan.methods == ("ppo", "ours", "ours-no-replay")
    ppo, ours = plan.trials[0].settings, plan.trials[1].settings
    # one core per trial: the physics threads, and PPO's update threads (the SAC learner keeps its 1)
    assert ppo.task["nthread"] == 1 and ppo.learner["update_threads"] == 1
    assert ours.task["nthread"] == 1 and "update_threads" not in ours.learner
    assert plan.trials[2].settings.ablations == {"no_replay": True}


def test_a_block_with_its_own_seeds_runs_only_those_in_the_sweeps_seed_order(tmp_path):
    # seeds [1, 0] in the file's order; the second block adds seed 2 alone (the rest ran in another sweep)
    plan = read_sweep(_write(tmp_path, TINY.replace("seeds = [0, 1]", "seeds = [1, 0]")
                             + '\n[[grid]]\nlabel = "more"\nalgos = ["ppo"]\nseeds = [2]\n'))
    assert [t.name for t in plan.trials] == ["ppo-s1", "ppo-s0", "more-ppo-s2"]
    assert plan.trials[2].settings.seed == 2 and plan.methods == ("ppo", "more-ppo")


def test_a_task_file_is_the_base_its_blocks_task_overrides_key_by_key(tmp_path):
    base = {"robot": "kid_biped", "episode_steps": 30, "reference_dataset": "none", "observation_history": 2}
    (tmp_path / "task.json").write_text(json.dumps(base))
    plan = read_sweep(_write(tmp_path, f"""steps = 64
cpus_per_trial = 1

[[grid]]
algos = ["ppo"]
task_file = "{tmp_path / 'task.json'}"
task = {{observation_history = 0}}
"""))
    task = plan.trials[0].settings.task
    # the file's values, the block's where it sets one, and the trial's threads: what `biped train --task` gets
    assert task == {"nthread": 1, "robot": "kid_biped", "episode_steps": 30, "reference_dataset": "none",
                    "observation_history": 0}
    train = trial_commands(plan.trials[0], tmp_path / "run", plan.evaluate, "new")[0]
    assert json.loads(train[train.index("--task") + 1]) == task


@pytest.mark.parametrize("task_file, message", [
    ("'missing.json'", "grid[0].task_file must be the path of a JSON task config, got 'missing.json'"),
    ("3", "grid[0].task_file must be the path of a JSON task config, got 3"),
    ("'" + "x" * 300 + "'", "grid[0].task_file must be the path of a JSON task config"),
    ("'{list}'", "grid[0].task_file {list}: expected a JSON object"),
    ("'{bad}'", "not a JSON task config"),
    ("'{unknown}'", "task: unknown key 'gamma'"),
])
def test_a_bad_task_file_is_one_line_naming_the_key(tmp_path, capsys, task_file, message):
    files = {"list": "[1, 2]", "bad": "{oops", "unknown": '{"gamma": 0.9}'}
    for name, text in files.items():
        (tmp_path / f"{name}.json").write_text(text)
    paths = {name: str(tmp_path / f"{name}.json") for name in files}
    task_file, message = task_file.format(**paths), message.format(**paths)
    path = _write(tmp_path, f"steps = 5\n[[grid]]\nalgos = ['ppo']\ntask_file = {task_file}\n")
    assert main(["sweep", str(path), "--list"]) == 2
    err = capsys.readouterr().err
    assert message in err and str(path) in err and err.count("\n") == 1


def test_a_wall_time_budget_reaches_the_commands_and_ends_a_trial(tmp_path):
    plan = read_sweep(_write(tmp_path, TINY.replace("steps = 64\n", "steps = 64\nwall_time = 90\n", 1)))
    trial, run_dir = plan.trials[0], tmp_path / "run"
    assert trial.settings.max_wall_time == 90.0
    train, _ = trial_commands(trial, run_dir, plan.evaluate, "new")
    resume, _ = trial_commands(trial, run_dir, plan.evaluate, "resume")
    assert train[train.index("--wall-time") + 1] == resume[resume.index("--wall-time") + 1] == "90.0"
    run_dir.mkdir()
    (run_dir / "config.json").write_text(json.dumps({"settings": json.loads(json.dumps(trial.settings.__dict__))}))
    summary = {"reason": "done", "budget": "wall_time", "samples": 32, "wall_time": 89.0}
    (run_dir / "summary.json").write_text(json.dumps(summary))
    assert trial_state(trial, run_dir, plan.evaluate) == "resume"  # 89 s of 90: not spent
    (run_dir / "summary.json").write_text(json.dumps({**summary, "wall_time": 90.5}))
    assert trial_state(trial, run_dir, plan.evaluate) == "evaluate"  # 32 of 64 samples, but the time is spent


def test_a_stress_test_joins_the_evaluation_and_its_marker(tmp_path):
    plan = read_sweep(_write(tmp_path, TINY.replace("steps = 20\n", "steps = 20\nstress = ['push_150', 'kp_0.8']\n")))
    trial, run_dir = plan.trials[0], tmp_path / "run"
    assert plan.evaluate.stress == ("push_150", "kp_0.8")
    analyze, stress = trial_commands(trial, run_dir, plan.evaluate, "evaluate")
    assert analyze[3] == "analyze" and stress[3] == "stress"
    assert stress[stress.index("--conditions") + 1] == "push_150,kp_0.8"
    assert stress[stress.index("--episodes") + 1] == "2" and stress[stress.index("--steps") + 1] == "20"
    assert stress[stress.index("--out") + 1] == str(run_dir / "eval-straight" / "stress")
    run_dir.mkdir()
    (run_dir / "config.json").write_text(json.dumps({"settings": json.loads(json.dumps(trial.settings.__dict__))}))
    (run_dir / "summary.json").write_text(json.dumps({"reason": "done", "samples": 64}))
    (run_dir / "eval-straight").mkdir()
    marker = run_dir / "eval-straight" / "trial.json"
    marker.write_text(json.dumps({"trial": trial.name, "samples": 64}))  # evaluated before the stress test was asked
    assert trial_state(trial, run_dir, plan.evaluate) == "evaluate"
    marker.write_text(json.dumps({"trial": trial.name, "samples": 64, "stress": ["push_150"]}))  # other conditions
    assert trial_state(trial, run_dir, plan.evaluate) == "evaluate"
    marker.write_text(json.dumps({"trial": trial.name, "samples": 64, "stress": ["push_150", "kp_0.8"]}))
    assert trial_state(trial, run_dir, plan.evaluate) == "done"
    # a sweep without a stress test reads the same marker without its stress key
    plain = read_sweep(_write(tmp_path, TINY, "plain.toml"))
    marker.write_text(json.dumps({"trial": trial.name, "samples": 64}))
    assert trial_state(plain.trials[0], run_dir, plain.evaluate) == "done"
    assert [c[3] for c in trial_commands(plain.trials[0], run_dir, plain.evaluate, "evaluate")] == ["analyze"]


def test_more_scenarios_join_the_evaluation_each_in_its_folder_and_in_the_marker(tmp_path):
    plan = read_sweep(_write(tmp_path, TINY.replace("steps = 20\n", "steps = 20\nalso = ['training', 'omni']\n")))
    trial, run_dir = plan.trials[0], tmp_path / "run"
    assert plan.evaluate.also == ("training", "omni")
    commands = trial_commands(trial, run_dir, plan.evaluate, "evaluate")
    assert [c[c.index("--scenario") + 1] for c in commands] == ["straight", "training", "omni"]
    assert [c[c.index("--out") + 1] for c in commands] == [str(run_dir / f"eval-{s}")
                                                          for s in ("straight", "training", "omni")]
    assert all(c[c.index("--steps") + 1] == "20" and c[c.index("--episodes") + 1] == "2" for c in commands)
    run_dir.mkdir()
    (run_dir / "config.json").write_text(json.dumps({"settings": json.loads(json.dumps(trial.settings.__dict__))}))
    (run_dir / "summary.json").write_text(json.dumps({"reason": "done", "samples": 64}))
    (run_dir / "eval-straight").mkdir()
    marker = run_dir / "eval-straight" / "trial.json"
    marker.write_text(json.dumps({"trial": trial.name, "samples": 64}))  # evaluated before `also` was asked
    assert trial_state(trial, run_dir, plan.evaluate) == "evaluate"
    marker.write_text(json.dumps({"trial": trial.name, "samples": 64, "also": ["training", "omni"]}))
    assert trial_state(trial, run_dir, plan.evaluate) == "done"


@pytest.mark.parametrize("text, message", [
    ("steps = 5\n[evaluate]\nalso = ['moon']\n[[grid]]\nalgos = ['ppo']\n", "evaluate.also must list"),
    ("steps = 5\n[[grid]]\nalgos = ['ppo']\nlabel = '../out'\n", "grid[0].label must be a plain name"),
    ("steps = 5\n[[grid]]\nalgos = ['ppo']\nlabel = '/abs'\n", "grid[0].label must be a plain name"),
    ("name = '../x'\nsteps = 5\n[[grid]]\nalgos = ['ppo']\n", "name must be a plain name"),
    ("steps = 5\n[evaluate]\nalso = 'training'\n[[grid]]\nalgos = ['ppo']\n", "evaluate.also must list"),
    ("steps = 5\n[evaluate]\nalso = ['omni']\n[[grid]]\nalgos = ['ppo']\n", "other than evaluate.scenario"),
    ("steps = 5\n[evaluate]\nalso = ['training', 'training']\n[[grid]]\nalgos = ['ppo']\n", "distinct scenarios"),
    ("steps = 5\n[evaluate]\nseed = -1\n[[grid]]\nalgos = ['ppo']\n", "evaluate.seed must be an integer >= 0"),
    ("steps = 5\n[[grid]]\nalgos = ['ppo']\nlr = 3\n", "grid[0]: unknown key 'lr'"),
    ("steps = 5\n[[grid]]\nalgos = ['dqn']\n", "unknown algorithm 'dqn'"),
    ("steps = 0\n[[grid]]\nalgos = ['ppo']\n", "steps must be an integer >= 1"),
    ("steps = 5\nseeds = [1, 1]\n[[grid]]\nalgos = ['ppo']\n", "seeds must differ"),
    ("steps = 5\n[[grid]]\nalgos = ['ppo']\nseeds = [0, 0]\n", "grid[0].seeds must differ"),
    ("steps = 5\n[[grid]]\nalgos = ['ppo']\nseeds = []\n", "grid[0].seeds must be a non-empty list"),
    ("steps = 5\n[[grid]]\nalgos = ['ppo']\nseeds = [-1]\n", "grid[0].seeds[] must be an integer >= 0"),
    ("steps = 5\n[[grid]]\nalgos = ['ppo']\n[[grid]]\nalgos = ['ppo']\n", "two trials are named 'ppo-s0'"),
    ("steps = 5\n[[grid]]\nalgos = ['ppo']\ntask = {gamma = 2}\n", "task: unknown key 'gamma'"),
    ("steps = 5\n[[grid]]\nalgos = ['ppo']\nablations = {no_replay = true}\n", "entropy-regularised learner only"),
    ("steps = 5\n[evaluate]\nscenario = 'moon'\n[[grid]]\nalgos = ['ppo']\n", "evaluate.scenario must be one of"),
    ("steps = 5\n[[grid]]\nalgos = ['ppo']\nparts = {init_state = {min_entropy = 0.5}}\n", "ppo has no init_state"),
    ("steps = = 5\n", "not a TOML sweep file"),
    ("steps = 5\nwall_time = -3\n[[grid]]\nalgos = ['ppo']\n", "wall_time must be a number of seconds > 0"),
    ("steps = 5\n[evaluate]\nstress = ['moon']\n[[grid]]\nalgos = ['ppo']\n", "evaluate.stress must list"),
    ("steps = 5\n[evaluate]\nstress = ['nominal']\n[[grid]]\nalgos = ['ppo']\n", "other than nominal"),
    ("steps = 5\n[evaluate]\nstress = 'push_150'\n[[grid]]\nalgos = ['ppo']\n", "evaluate.stress must list"),
    ("steps = 5\n[evaluate]\nstress = ['kp_0.8', 'kp_0.8']\n[[grid]]\nalgos = ['ppo']\n", "a condition twice"),
])
def test_a_bad_sweep_file_is_one_line_naming_the_key(tmp_path, capsys, text, message):
    path = _write(tmp_path, text)
    assert main(["sweep", str(path), "--list"]) == 2
    err = capsys.readouterr().err
    assert message in err and str(path) in err and err.count("\n") == 1


def test_the_shipped_sweep_files_are_valid():
    files = sorted((ROOT / "configs" / "sweeps").glob("*.toml"))
    assert files
    for path in files:
        assert read_sweep(path).trials


def test_without_ray_the_cli_says_how_to_install_it(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)
    assert main(["sweep", str(_write(tmp_path, TINY)), "--out", str(tmp_path / "out")]) == 2
    assert 'pip install -e ".[cluster]"' in capsys.readouterr().err


def test_only_runs_the_named_trials_and_refuses_an_unknown_one(tmp_path, capsys, monkeypatch):
    path, out = _write(tmp_path, TINY), tmp_path / "out"
    plan = read_sweep(path)
    assert [t.name for t in select_trials(plan, ["ppo-s1"])] == ["ppo-s1"]
    assert [t.name for t in select_trials(plan, ["ppo-s1", "ppo-s0"])] == ["ppo-s0", "ppo-s1"]  # the plan's order
    assert [t.name for t in select_trials(plan, None)] == ["ppo-s0", "ppo-s1"]
    assert main(["sweep", str(path), "--out", str(out), "--list", "--only", "ppo-s1"]) == 0
    assert capsys.readouterr().out == "ppo-s1: new\n"
    assert main(["sweep", str(path), "--out", str(out), "--only", "ppo-s7"]) == 2
    err = capsys.readouterr().err
    assert "--only ppo-s7: no such trial" in err and "ppo-s0, ppo-s1" in err and err.count("\n") == 1
    # ppo-s0 is done (a collected trial's files suffice): --only ppo-s0 has nothing to run, so Ray is never
    # imported, and ppo-s1 stays new in sweep.json although the sweep without --only would run it
    monkeypatch.setitem(sys.modules, "ray", None)
    done = out / "ppo-s0"
    (done / "eval-straight").mkdir(parents=True)
    (done / "config.json").write_text(json.dumps({"settings": plan.trials[0].settings.__dict__}))
    (done / "summary.json").write_text(json.dumps({"reason": "done", "samples": 64, "wall_time": 1.0}))
    (done / "eval-straight" / "trial.json").write_text(json.dumps({"trial": "ppo-s0", "samples": 64}))
    status = run_sweep(plan, out, report=lambda line: None, only=["ppo-s0"])
    assert {n: t["state"] for n, t in status["trials"].items()} == {"ppo-s0": "done", "ppo-s1": "new"}
    assert main(["sweep", str(path), "--out", str(out)]) == 2  # without --only, ppo-s1 needs Ray
    assert 'pip install -e ".[cluster]"' in capsys.readouterr().err


def test_a_two_trial_sweep_runs_on_local_ray_resumes_and_skips(tmp_path, capsys):
    pytest.importorskip("ray")
    path, out = _write(tmp_path, TINY.replace("steps = 20\n", "steps = 20\nstress = ['push_150']\n")), tmp_path / "out"
    plan = read_sweep(path)
    # trial ppo-s1 was interrupted halfway: its run folder holds 32 of its 64 samples
    half = plan.trials[1]
    assert main(["train", "--algo", "ppo", "--seed", "1", "--steps", "32", "--envs", "4", "--out",
                 str(out / half.name), "--no-progress", "--task", json.dumps(half.settings.task),
                 "--learner", json.dumps(half.settings.learner), "--parts", "{}"]) == 0
    assert [trial_state(t, out / t.name, plan.evaluate) for t in plan.trials] == ["new", "resume"]
    assert trial_commands(half, out / half.name, plan.evaluate, "resume")[0][3:6] == ["train", "--resume",
                                                                                     str(out / half.name)]
    capsys.readouterr()
    assert main(["sweep", str(path), "--out", str(out), "--cpus", "2"]) == 0
    printed = capsys.readouterr().out
    assert "2 trials to run, 2 at a time (1 of 2 cores each)" in printed and "2 of 2 trials done" in printed
    status = json.loads((out / "sweep.json").read_text())
    assert {n: t["state"] for n, t in status["trials"].items()} == {"ppo-s0": "done", "ppo-s1": "done"}
    for t in plan.trials:
        run = out / t.name
        assert json.loads((run / "summary.json").read_text())["samples"] == 64
        assert json.loads((run / "eval-straight" / "metrics.json").read_text())["episodes"] == 2
        stress = json.loads((run / "eval-straight" / "stress" / "metrics.json").read_text())
        assert [c["name"] for c in stress["conditions"]] == ["nominal", "push_150"] and stress["episodes"] == 2
        rows = (run / "metrics.csv").read_text().splitlines()
        assert [r.split(",")[0] for r in rows[1:]] == ["1", "2"]  # the resumed trial continued, no row twice
    assert "--resume" in (out / half.name / "sweep.log").read_text()
    # run again: every trial is done, nothing is rerun and Ray is not even started
    stamp = (out / "ppo-s0" / "summary.json").stat().st_mtime_ns
    assert main(["sweep", str(path), "--out", str(out)]) == 0
    assert "ppo-s0: done" in capsys.readouterr().out
    assert (out / "ppo-s0" / "summary.json").stat().st_mtime_ns == stamp
    # the finished trials' small files, collected: enough for the comparison, without checkpoints or policies
    copy = tmp_path / "copy"
    assert main(["sweep", str(path), "--out", str(out), "--collect", str(copy)]) == 0
    assert "2 of 2 trials (ppo-s0, ppo-s1)" in capsys.readouterr().out
    assert sorted(str(f.relative_to(copy)) for f in copy.rglob("*.*")) == sorted(
        [f"{n}/{f}" for n in ("ppo-s0", "ppo-s1") for f in ("config.json", "metrics.csv", "summary.json",
                                                             "machine.json", "eval-straight/metrics.json",
                                                             "eval-straight/trial.json",
                                                             "eval-straight/stress/metrics.json")]
        + ["sweep.json"])
    assert json.loads((copy / "sweep.json").read_text())["trials"].keys() == {"ppo-s0", "ppo-s1"}
    # a collected trial is a done trial: copied into a new machine's sweep folder, it is not rerun
    assert [trial_state(t, copy / t.name, plan.evaluate) for t in plan.trials] == ["done", "done"]
    assert main(["analyze", "--compare", str(copy), "--out", str(tmp_path / "cmp"), "--reps", "100"]) == 0
    compared = (tmp_path / "cmp" / "compare.md").read_text()
    assert "| ppo | 2 |" in compared and "push_150: falls per robot" in compared
    assert "bare `mujoco.rollout` samples/s (`machine.json`, 2 of 2 trials)" in compared
    assert main(["sweep", str(path), "--out", str(tmp_path / "nowhere"), "--collect", str(copy)]) == 2
    assert main(["sweep", str(path), "--out", str(out), "--collect", str(out)]) == 2
    assert "that is the sweep folder itself" in capsys.readouterr().err
    # a run folder made with other settings is refused, naming what differs
    other = read_sweep(_write(tmp_path, TINY.replace("episode_steps = 12", "episode_steps = 14"), "other.toml"))
    with pytest.raises(ValueError, match="trial ppo-s0: .* holds a run with another task"):
        run_sweep(other, out, report=lambda line: None)


def test_a_training_stopped_by_a_signal_is_not_evaluated(tmp_path):
    from biped.apps.sweep import execute_trial
    from biped.apps.sweep_plan import Evaluation

    summary = str(tmp_path / "summary.json")
    stopped = f"import json; json.dump({{'reason': 'signal', 'samples': 32}}, open({summary!r}, 'w'))"
    evaluated = f"open({str(tmp_path / 'evaluated')!r}, 'w')"
    result = execute_trial("t", [[sys.executable, "-c", stopped, "train"],
                                 [sys.executable, "-c", evaluated, "analyze"]], str(tmp_path), 1, Evaluation())
    assert result["interrupted"] and not (tmp_path / "evaluated").exists()


def _sigterm_child(marker: Path, started: Path | None = None) -> str:
    """A command's script that writes ``started`` (if given), sleeps 60 s and writes ``marker`` on SIGTERM."""
    announce = f"open({str(started)!r}, 'w')\n" if started is not None else ""
    return ("import signal, sys, time\n"
            f"def stop(*_): open({str(marker)!r}, 'w'); sys.exit(0)\n"
            "signal.signal(signal.SIGTERM, stop)\n"
            f"{announce}time.sleep(60)\n")


def test_an_interrupt_of_a_running_trial_passes_sigterm_to_its_command(tmp_path):
    # Ray's cancel raises KeyboardInterrupt in the task, but may not deliver it while the task sleeps
    # (ray-project/ray#32954), so the interrupt is raised here by a timer, once the command is running.
    import signal

    from biped.apps.sweep import execute_trial
    from biped.apps.sweep_plan import Evaluation

    marker, started = tmp_path / "got-sigterm", tmp_path / "started"
    child = _sigterm_child(marker, started)

    def interrupt_once_started(*_):
        if not started.exists():
            signal.setitimer(signal.ITIMER_REAL, 0.1)
            return
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGALRM, interrupt_once_started)
    signal.setitimer(signal.ITIMER_REAL, 0.1)
    try:
        with pytest.raises(KeyboardInterrupt):
            execute_trial("t", [[sys.executable, "-c", child, "train"]], str(tmp_path / "t"), 1, Evaluation())
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)
    assert marker.exists()  # the command got SIGTERM (biped train stops at a checkpoint on it)


def test_the_sweeps_stop_file_stops_a_running_trial_and_starts_no_other_command(tmp_path):
    import threading
    import time

    from biped.apps.sweep import STOP_FILE, execute_trial
    from biped.apps.sweep_plan import Evaluation

    run_dir, marker, started = tmp_path / "t", tmp_path / "got-sigterm", tmp_path / "started"
    child = _sigterm_child(marker, started)
    later = f"open({str(tmp_path / 'second-ran')!r}, 'w')"

    def stop_once_started() -> None:
        """What a stopping sweep writes, once the command has its SIGTERM handler (an event, not a delay)."""
        while not started.exists():
            time.sleep(0.01)
        (tmp_path / STOP_FILE).touch()

    threading.Thread(target=stop_once_started, daemon=True).start()
    with pytest.raises(KeyboardInterrupt, match=STOP_FILE):
        execute_trial("t", [[sys.executable, "-c", child, "train"], [sys.executable, "-c", later, "analyze"]],
                      str(run_dir), 1, Evaluation())
    # the marker is written only on SIGTERM: the 60 s sleep was cut short, and the next command never ran
    assert marker.exists() and not (tmp_path / "second-ran").exists()
    # with the file still there, a trial that has not started runs nothing
    result = execute_trial("u", [[sys.executable, "-c", later, "analyze"]], str(tmp_path / "u"), 1, Evaluation())
    assert result["interrupted"] and not (tmp_path / "second-ran").exists()


def test_an_address_where_nothing_listens_is_refused_at_once():
    """``--address`` is probed once (Ray itself retries for minutes); a listening port passes, a closed one not."""
    import socket

    from biped.apps.sweep import check_reachable

    with socket.socket() as server:
        server.bind(("127.0.0.1", 0))
        server.listen()
        port = server.getsockname()[1]
        check_reachable(f"127.0.0.1:{port}")
        check_reachable(f"ray://127.0.0.1:{port}")
    with pytest.raises(ValueError, match=f"127.0.0.1:{port}: no Ray cluster answers there"):
        check_reachable(f"127.0.0.1:{port}")
    for bad in ("127.0.0.1", "host:0", "host:65536", ":80", "host:http"):
        with pytest.raises(ValueError, match="give host:port"):
            check_reachable(bad)
    check_reachable("auto")
