"""``biped sweep``: a grid of trials (``biped train`` then ``biped analyze``) on Ray, resumable.

    biped sweep configs/sweeps/compare.toml --out ~/runs/compare          # a local Ray sized to this machine
    biped sweep configs/sweeps/compare.toml --out /shared/compare --address auto   # an existing cluster

Each trial runs in its own process under a Ray task that reserves ``cpus_per_trial`` cores, so trials never
oversubscribe a machine (a local instance is started with this machine's cores). Run again, a sweep skips
finished trials, resumes interrupted ones from their newest checkpoint (``biped train --resume``, also to a
larger ``steps``), and evaluates policies that were trained but not evaluated. Ctrl-C (or SIGTERM) stops
every running trial at a checkpoint. A cluster's nodes must all see ``--out`` (a shared file system).
Ray is an optional extra: ``pip install -e ".[cluster]"``.
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

from biped.apps.args import number_arg
from biped.core.io import read_json, save_json
from biped.core.processes import die_with_parent
from biped.core.validate import AT_LEAST_ONE

if TYPE_CHECKING:
    from biped.apps.sweep_plan import Evaluation, SweepPlan, Trial

#: what a trial still needs: everything, the rest of its training, its evaluation, or nothing
STATES = ("new", "resume", "evaluate", "done")
_MATCHED = ("algo", "seed", "num_envs", "task", "learner", "parts", "ablations")


def _without_threads(settings: dict[str, Any]) -> dict[str, Any]:
    from biped.apps.sweep_plan import THREAD_KEYS

    out = {k: settings.get(k) for k in _MATCHED}
    for key, names in THREAD_KEYS.items():
        out[key] = {k: v for k, v in (out[key] or {}).items() if k not in names}
    return out


def budget_spent(trial: Trial, summary: dict[str, Any]) -> bool:
    """Whether a training's ``summary.json`` has spent the trial's budget (its samples or its wall time)."""
    from learning.runner import RunnerConfig

    s = trial.settings
    budgets = RunnerConfig(s.total_samples, max_wall_time=s.max_wall_time)
    return budgets.budget_spent(int(summary.get("samples", 0)), float(summary.get("wall_time", 0.0))) is not None


def trial_state(trial: Trial, run_dir: Path, evaluate: Evaluation) -> str:
    """What ``trial`` still needs, read from its run folder (one of :data:`STATES`).

    Raises:
        ValueError: The folder holds a run started with other settings (one line, naming the first).
    """
    if not (run_dir / "config.json").is_file():
        return "new"
    saved = read_json(run_dir / "config.json").get("settings", {})
    want = _without_threads(json.loads(json.dumps(trial.settings.__dict__)))
    have = _without_threads(saved)
    differing = [k for k in _MATCHED if want[k] != have[k]]
    if differing:
        raise ValueError(f"trial {trial.name}: {run_dir} holds a run with another {differing[0]} "
                         f"({have[differing[0]]!r}, the sweep asks for {want[differing[0]]!r}); use another --out")
    summary = run_dir / "summary.json"
    if not summary.is_file():
        return "resume"
    done = read_json(summary)
    if done.get("reason") != "done" or not budget_spent(trial, done):
        return "resume"
    marker = run_dir / evaluate.folder / "trial.json"
    if not marker.is_file() or read_json(marker) != evaluation_marker(trial.name, done.get("samples"), evaluate):
        return "evaluate"
    return "done"


def evaluation_marker(name: str, samples: int | None, evaluate: Evaluation) -> dict[str, Any]:
    """What a trial's ``trial.json`` says once its evaluation ran: on which samples, with which stress test."""
    return {"trial": name, "samples": samples, **({"stress": list(evaluate.stress)} if evaluate.stress else {}),
            **({"also": list(evaluate.also)} if evaluate.also else {})}


def trial_commands(trial: Trial, run_dir: Path, evaluate: Evaluation, state: str) -> list[list[str]]:
    """The ``biped`` command lines that take ``trial`` from ``state`` to done."""
    from biped.apps.sweep_plan import scenario_folder

    s = trial.settings
    biped = [sys.executable, "-m", "biped"]
    train = [*biped, "train", "--algo", s.algo, "--seed", str(s.seed), "--steps", str(s.total_samples),
             "--envs", str(s.num_envs), "--out", str(run_dir), "--no-progress", "--task", json.dumps(s.task),
             "--learner", json.dumps(s.learner), "--parts", json.dumps(s.parts)]
    for name, value in s.ablations.items():
        flag = "--" + name.replace("_", "-")
        train += [flag, str(value)] if name == "fixed_entropy" else [flag] if value else []
    resume = [*biped, "train", "--resume", str(run_dir), "--steps", str(s.total_samples), "--no-progress"]
    if s.max_wall_time is not None:
        train += ["--wall-time", str(s.max_wall_time)]
        resume += ["--wall-time", str(s.max_wall_time)]
    evaluation = [[*biped, "analyze", "--policy", str(run_dir), "--scenario", scenario, "--episodes",
                   str(evaluate.episodes), "--steps", str(evaluate.steps), "--seed", str(evaluate.seed),
                   "--out", str(run_dir / scenario_folder(scenario)), "--no-figures"]
                  for scenario in (evaluate.scenario, *evaluate.also)]
    if evaluate.stress:
        evaluation.append([*biped, "stress", "--policy", str(run_dir), "--conditions", ",".join(evaluate.stress),
                           "--episodes", str(evaluate.episodes), "--steps", str(evaluate.steps), "--seed",
                           str(evaluate.seed), "--out", str(run_dir / evaluate.stress_folder), "--no-figures"])
    return {"new": [train, *evaluation], "resume": [resume, *evaluation], "evaluate": evaluation, "done": []}[state]


#: the file a stopping sweep writes into its folder; every trial polls it, since Ray's cancellation can miss
#: a task that is just starting (seen once: a trial started as the sweep was stopped and trained on)
STOP_FILE = ".stopping"


def _wait(proc: subprocess.Popen, stop_file: Path) -> int:
    """Wait for ``proc`` in short polls, so that a cancellation arrives within a second.

    Ray cancels a running task by raising an exception asynchronously in its thread, which a blocking wait
    would hold off until the child exits; ``stop_file`` appearing raises the same ``KeyboardInterrupt``.
    """
    while True:
        try:
            return proc.wait(timeout=1.0)
        except subprocess.TimeoutExpired:
            if stop_file.exists():
                raise KeyboardInterrupt(f"{stop_file} appeared") from None


def execute_trial(name: str, commands: list[list[str]], run_dir: str, cpus: int, evaluate: Evaluation) -> dict:
    """Run a trial's commands one after another (in a Ray worker); their output goes to ``run_dir/sweep.log``.

    A cancellation (Ray raises KeyboardInterrupt in the task, or the sweep folder's :data:`STOP_FILE`
    appears) is passed on to the running command as SIGTERM, which stops ``biped train`` at a checkpoint;
    the trial resumes from it on the next sweep. With the stop file there, no further command starts. A
    training that stopped before its steps (a signal) is not evaluated.
    """
    run_path = Path(run_dir)
    stop_file = run_path.parent / STOP_FILE
    run_path.mkdir(parents=True, exist_ok=True)
    env = {**os.environ, "OMP_NUM_THREADS": str(cpus), "MKL_NUM_THREADS": str(cpus)}
    t0 = time.time()
    summary: dict[str, Any] = {}
    with open(run_path / "sweep.log", "a") as log:
        for argv in commands:
            if stop_file.exists():
                return {"name": name, "rc": 0, "interrupted": True, "seconds": time.time() - t0}
            log.write(f"\n$ {' '.join(argv)}\n")
            log.flush()
            proc = subprocess.Popen(argv, stdout=log, stderr=subprocess.STDOUT, env=env,
                                    preexec_fn=die_with_parent)  # noqa: PLW1509 - only prctl, async-signal-safe
            try:
                rc = _wait(proc, stop_file)
            except BaseException:
                proc.send_signal(signal.SIGTERM)
                proc.wait()
                raise
            if rc != 0:
                return {"name": name, "rc": rc, "failed": argv[3], "seconds": time.time() - t0}
            if argv[3] == "train":
                summary = read_json(run_path / "summary.json")
                if summary.get("reason") != "done":
                    return {"name": name, "rc": 0, "interrupted": True, "seconds": time.time() - t0}
    if commands:  # the evaluation ran on these samples: the marker a later sweep checks
        summary = summary or read_json(run_path / "summary.json")  # a trial that was trained already
        save_json(run_path / evaluate.folder / "trial.json", evaluation_marker(name, summary.get("samples"), evaluate))
    return {"name": name, "rc": 0, "seconds": time.time() - t0}


def _import_ray() -> Any:  # noqa: ANN401 - the ray module
    try:
        import ray
    except ImportError:
        raise ValueError('biped sweep runs on Ray, an optional extra: pip install -e ".[cluster]"') from None
    return ray


def _start_ray(ray: Any, address: str | None, cpus: int | None) -> int:  # noqa: ANN401
    """Connect to ``address`` or start a local instance with ``cpus`` cores; returns the cluster's cores."""
    quiet = {"include_dashboard": False, "log_to_driver": False, "logging_level": logging.WARNING,
             "configure_logging": False}
    if address:
        check_reachable(address)
        ray.init(address=address, **quiet)
    else:
        ray.init(num_cpus=cpus or os.cpu_count() or 1, object_store_memory=100 * 1024**2, **quiet)
    return int(ray.cluster_resources().get("CPU", 0))


#: How long ``--address`` may take to answer a TCP connect [s] (Ray itself would retry for minutes).
CONNECT_TIMEOUT = 5.0


def check_reachable(address: str) -> None:
    """Refuse, in one line, a ``--address`` (``host:port`` or ``ray://host:port``) where nothing listens.

    ``auto`` and ``local`` are Ray's own lookups and pass as they are.
    """
    if address in ("auto", "local"):
        return
    host, sep, port = address.removeprefix("ray://").rpartition(":")
    if not sep or not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise ValueError(f"--address {address!r}: give host:port, ray://host:port, auto or local")
    try:
        socket.create_connection((host.strip("[]"), int(port)), timeout=CONNECT_TIMEOUT).close()
    except OSError as err:
        raise ValueError(f"--address {address}: no Ray cluster answers there ({err.strerror or err}); start one "
                         "with `ray start --head`, or leave --address out for a local one") from None


def _status(plan: SweepPlan, states: dict[str, str], results: dict[str, dict]) -> dict[str, Any]:
    evaluate = {k: v for k, v in plan.evaluate.__dict__.items() if k != "also" or v}  # as sweeps before `also`
    return {"name": plan.name, "file": str(plan.path), "evaluate": evaluate,
            "cpus_per_trial": plan.cpus_per_trial,
            "trials": {t.name: {"method": t.method, "algo": t.settings.algo, "seed": t.settings.seed,
                                "steps": t.settings.total_samples, "state": states[t.name],
                                **({"wall_time": t.settings.max_wall_time} if t.settings.max_wall_time else {}),
                                **({"last": results[t.name]} if t.name in results else {})} for t in plan.trials}}


def select_trials(plan: SweepPlan, only: list[str] | None) -> list[Trial]:
    """The trials of ``plan`` named in ``only`` (all of them without it), in the plan's order.

    Raises:
        ValueError: ``only`` names a trial the plan does not have (one line, naming it).
    """
    if only is None:
        return list(plan.trials)
    names = [t.name for t in plan.trials]
    unknown = [n for n in only if n not in names]
    if unknown:
        raise ValueError(f"--only {unknown[0]}: no such trial in {plan.path} (its trials: {', '.join(names)})")
    return [t for t in plan.trials if t.name in only]


def run_sweep(plan: SweepPlan, out: Path, address: str | None = None, cpus: int | None = None,
              report: Any = print, only: list[str] | None = None) -> dict[str, Any]:  # noqa: ANN401
    """Bring every trial of ``plan`` (or those named in ``only``) to done on Ray; returns ``out/sweep.json``.

    ``report`` is a print-like callable. ``sweep.json`` lists every trial of the plan, run or not.
    """
    out.mkdir(parents=True, exist_ok=True)
    states = {t.name: trial_state(t, out / t.name, plan.evaluate) for t in plan.trials}
    todo = [t for t in select_trials(plan, only) if states[t.name] != "done"]
    results: dict[str, dict] = {}
    save_json(out / "sweep.json", _status(plan, states, results))
    for t in plan.trials:
        report(f"{t.name}: {states[t.name]}")
    if not todo:
        return _status(plan, states, results)
    ray = _import_ray()
    (out / STOP_FILE).unlink(missing_ok=True)  # a stop of an earlier run
    cores = _start_ray(ray, address, cpus)
    try:
        if cores < plan.cpus_per_trial:
            raise ValueError(f"cpus_per_trial {plan.cpus_per_trial} exceeds the {cores} cores Ray offers "
                             "(lower it in the sweep file, or give a larger --cpus / cluster)")
        task = ray.remote(execute_trial).options(num_cpus=plan.cpus_per_trial, max_retries=0)
        pending = {task.remote(t.name, trial_commands(t, (out / t.name).resolve(), plan.evaluate, states[t.name]),
                               str((out / t.name).resolve()), plan.cpus_per_trial, plan.evaluate): t
                   for t in todo}
        report(f"sweep {plan.name}: {len(todo)} trials to run, {cores // plan.cpus_per_trial} at a time "
               f"({plan.cpus_per_trial} of {cores} cores each)")
        stopping = False

        def stop(signum: int, frame: Any) -> None:  # noqa: ANN401
            nonlocal stopping
            if not stopping:
                stopping = True
                report("sweep: stopping every running trial at a checkpoint (run the sweep again to resume)")
                (out / STOP_FILE).touch()
                for ref in pending:
                    ray.cancel(ref, force=False)

        previous = {s: signal.signal(s, stop) for s in (signal.SIGINT, signal.SIGTERM)}
        try:
            while pending:
                done, _ = ray.wait(list(pending), num_returns=1)
                trial = pending.pop(done[0])
                try:
                    result = ray.get(done[0])
                except (ray.exceptions.TaskCancelledError, ray.exceptions.RayTaskError) as err:
                    result = {"name": trial.name, "rc": None, "error": type(err).__name__}
                results[trial.name] = result
                states[trial.name] = trial_state(trial, out / trial.name, plan.evaluate)
                save_json(out / "sweep.json", _status(plan, states, results))
                report(f"{trial.name}: {states[trial.name]}"
                       + (f" ({result['seconds'] / 60:.1f} min)" if "seconds" in result else "")
                       + (f"; `{result['failed']}` exited {result['rc']}, see {out / trial.name}/sweep.log"
                          if result.get("rc") else ""))
        finally:
            for s, handler in previous.items():
                signal.signal(s, handler)
    finally:
        ray.shutdown()
        (out / STOP_FILE).unlink(missing_ok=True)
    return _status(plan, states, results)


#: a finished trial's small files, what ``biped analyze --compare`` and a reader need (no checkpoints, no policy);
#: ``machine.json`` too where the trial has one (trials trained before it existed do not)
TRIAL_FILES = ("config.json", "metrics.csv", "summary.json")
EVAL_FILES = ("metrics.json", "trial.json")
STRESS_FILES = ("metrics.json",)
ALSO_FILES = ("metrics.json",)


def collect(plan: SweepPlan, out: Path, dest: Path) -> list[str]:
    """Copy the finished trials' small files from ``out`` into ``dest``, with a ``sweep.json`` of those trials.

    ``biped analyze --compare DEST`` then rebuilds the comparison without the run folders' checkpoints and
    policies, e.g. from a copy committed to a repository. Returns the trials copied.
    """
    from biped.apps.sweep_plan import scenario_folder
    from biped.eval.machine import MACHINE_FILE

    states = {t.name: trial_state(t, out / t.name, plan.evaluate) for t in plan.trials}
    done = [t.name for t in plan.trials if states[t.name] == "done"]
    for name in done:
        folders = [("", TRIAL_FILES), (plan.evaluate.folder, EVAL_FILES),
                   *((scenario_folder(a), ALSO_FILES) for a in plan.evaluate.also)]
        folders += [(plan.evaluate.stress_folder, STRESS_FILES)] if plan.evaluate.stress else []
        for folder, files in folders:
            (dest / name / folder).mkdir(parents=True, exist_ok=True)
            for file in files:
                shutil.copyfile(out / name / folder / file, dest / name / folder / file)
        if (out / name / MACHINE_FILE).is_file():
            shutil.copyfile(out / name / MACHINE_FILE, dest / name / MACHINE_FILE)
    status = _status(plan, states, {})
    status["trials"] = {name: status["trials"][name] for name in done}
    save_json(dest / "sweep.json", status)
    return done


def collect_destination(dest: str, out: Path, what: str) -> Path:
    """``--collect DEST`` checked against the ``what`` folder ``out`` it copies from (one-line errors)."""
    if not out.is_dir():
        raise FileNotFoundError(f"{out}: no {what} folder there")
    if Path(dest).resolve() == out.resolve():
        raise ValueError(f"--collect {dest}: that is the {what} folder itself; name another folder")
    if Path(dest).exists() and not Path(dest).is_dir():
        raise ValueError(f"--collect {dest}: a file is there, not a folder")
    return Path(dest)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``biped sweep``."""
    parser.add_argument("file", help="sweep file (TOML: algorithms × overrides × seeds; configs/sweeps/)")
    parser.add_argument("--out", default=None, help="sweep folder, one run folder per trial (default runs/sweeps/NAME)")
    parser.add_argument("--address", default=None,
                        help="an existing Ray cluster ('auto' or host:port); default: a local instance")
    parser.add_argument("--cpus", type=number_arg(int, AT_LEAST_ONE), default=None,
                        help="cores of the local Ray instance (default: this machine's)")
    parser.add_argument("--only", nargs="+", default=None, metavar="TRIAL",
                        help="run only these trials of the file (e.g. ours-no-replay-s0); the others stay as they are")
    parser.add_argument("--list", action="store_true", help="list the trials and what each still needs; run nothing")
    parser.add_argument("--collect", default=None, metavar="DEST",
                        help="copy the finished trials' small files (config, metrics, summary, evaluation) and a "
                             "sweep.json of them into DEST, for `biped analyze --compare DEST`; run nothing")


def run(args: argparse.Namespace) -> int:
    """Run (or list) a sweep; exit 1 when a trial failed."""
    from biped.apps.sweep_plan import read_sweep

    plan = read_sweep(args.file)
    out = Path(args.out or f"runs/sweeps/{plan.name}")
    chosen = select_trials(plan, args.only)
    if args.list:
        for t in chosen:
            print(f"{t.name}: {trial_state(t, out / t.name, plan.evaluate)}")
        return 0
    if args.collect:
        copied = collect(plan, out, collect_destination(args.collect, out, "sweep"))
        print(f"{args.collect}: {len(copied)} of {len(plan.trials)} trials ({', '.join(copied) or 'none finished'})")
        return 0
    status = run_sweep(plan, out, args.address, args.cpus, only=args.only)
    left = [n for n, t in status["trials"].items() if t["state"] != "done"]
    print(f"{out}/sweep.json: {len(status['trials']) - len(left)} of {len(status['trials'])} trials done"
          + (f"; run again to finish {', '.join(left)}" if left else
             f"; statistics: biped analyze --compare {out}"))
    failed = [n for n, t in status["trials"].items() if (t.get("last") or {}).get("rc")]
    return 1 if failed else 0
