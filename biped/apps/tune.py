"""``biped tune``: the same Optuna search budget for every method, on tuning seeds; each method's best settings.

    biped tune configs/tune/compare.toml --out ~/runs/tune        # run (again: it resumes)
    biped tune configs/tune/compare.toml --out ~/runs/tune --list # what is done; run nothing
    biped tune configs/tune/compare.toml --out ~/runs/tune --collect docs/data/tune  # the journal, to commit

The method with the fewest complete trials goes next, so a tuning stopped at any point has given every
method the same number of trials (±1). A trial trains one run per tuning seed (``biped train``, then ``biped analyze``,
through :func:`biped.apps.sweep.execute_trial`) and scores the mean of the plan's objective over them.
Each method's study is an Optuna journal file (``OUT/METHOD/study.log``, append-only, so a crash loses
nothing written); a trial interrupted mid-run is finished with its own parameters on the next call, its runs
resuming from their checkpoints. ``OUT/tune.json`` holds every trial and each method's best parameters.
"""

from __future__ import annotations

import argparse
import math
import shutil
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from biped.apps.sweep import collect_destination, execute_trial, trial_commands, trial_state
from biped.core.io import read_json, save_json, write_atomic

if TYPE_CHECKING:
    from biped.apps.sweep_plan import Trial
    from biped.apps.tune_plan import TuneMethod, TunePlan

#: runs a trial's run (its name, commands, folder, cores, evaluation) and returns execute_trial's record
Executor = Callable[..., dict[str, Any]]


def _study(plan: TunePlan, method: TuneMethod, out: Path) -> Any:  # noqa: ANN401 - an optuna Study
    import optuna
    from optuna.storages import JournalStorage
    from optuna.storages.journal import JournalFileBackend

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    folder = out / method.name
    folder.mkdir(parents=True, exist_ok=True)
    storage = JournalStorage(JournalFileBackend(str(folder / "study.log")))
    return optuna.create_study(study_name=method.name, storage=storage, sampler=_sampler(plan, 0),
                               load_if_exists=True, direction="maximize" if plan.maximize else "minimize")


def _sampler(plan: TunePlan, asked: int) -> Any:  # noqa: ANN401 - an optuna sampler
    """The sampler for a study's next ask, after ``asked`` trials: seeded by the plan's seed and that count.

    Seeding by the history, not once per process, makes a tune that was stopped and started again ask what
    an uninterrupted one asks; a sampler seeded once replayed its first suggestion after every restart (the
    same parameters trained twice).
    """
    import optuna

    return optuna.samplers.TPESampler(seed=plan.sampler_seed + asked, n_startup_trials=max(1, plan.trials // 3))


def score_run(plan: TunePlan, run_dir: Path) -> float:
    """The objective of one finished and evaluated run (``biped analyze --compare``'s final metric)."""
    from biped.apps.tune_plan import objective_value
    from biped.viz.sweep_report import trial_scores
    from biped.viz.training import read_metrics_csv

    metrics = read_json(run_dir / plan.evaluate.folder / "metrics.json")
    return float(objective_value(plan.objective, trial_scores(read_metrics_csv(run_dir), metrics)))


def _run(plan: TunePlan, out: Path, trial: Trial, execute: Executor) -> float | None:
    """Train and evaluate one run as needed; its objective, or None if it was interrupted."""
    run_dir = out / trial.method / trial.name.removeprefix(f"{trial.method}-")
    state = trial_state(trial, run_dir, plan.evaluate)
    if state != "done":
        record = execute(trial.name, trial_commands(trial, run_dir, plan.evaluate, state), str(run_dir),
                         plan.cpus_per_trial, plan.evaluate)
        if record.get("rc"):
            raise RuntimeError(f"trial run {trial.name} failed in `biped {record.get('failed')}`; see "
                               f"{run_dir}/sweep.log")
        if record.get("interrupted"):
            return None
    return score_run(plan, run_dir)


def run_tune(plan: TunePlan, out: Path, execute: Executor = execute_trial) -> dict[str, Any]:
    """Run the plan until every method has ``plan.trials`` complete trials (or a run is interrupted)."""
    from optuna.trial import TrialState

    studies = {m.name: _study(plan, m, out) for m in plan.methods}
    while True:
        complete = {m.name: len(studies[m.name].get_trials(states=(TrialState.COMPLETE,))) for m in plan.methods}
        method = min(plan.methods, key=lambda m: complete[m.name])  # the one behind (first in the file on a tie)
        if complete[method.name] >= plan.trials:
            return write_status(plan, out, studies)
        study = studies[method.name]
        stale = study.get_trials(states=(TrialState.RUNNING,))
        if stale:  # asked by a call that stopped: finish it with its own parameters
            number, params = stale[0].number, stale[0].params
        else:
            study.sampler = _sampler(plan, len(study.trials))
            asked = study.ask({p.name: p.distribution() for p in method.space})
            number, params = asked.number, asked.params
        values = [_run(plan, out, plan.run_trial(method, number, seed, params), execute) for seed in plan.seeds]
        if any(v is None for v in values):
            return write_status(plan, out, studies)
        study.tell(number, float(np.mean(values)))


def write_status(plan: TunePlan, out: Path, studies: dict[str, Any]) -> dict[str, Any]:
    """Write ``OUT/tune.json``: per method, every trial (parameters, value, state) and the best one."""
    from optuna.trial import TrialState

    status: dict[str, Any] = {"name": plan.name, "file": str(plan.path), "objective": plan.objective,
                              "maximize": plan.maximize, "trials_per_method": plan.trials,
                              "seeds": list(plan.seeds), "methods": {}}
    methods = {m.name: m for m in plan.methods}
    for name, study in studies.items():
        done = study.get_trials(states=(TrialState.COMPLETE,))
        best = (max if plan.maximize else min)(done, key=lambda t: t.value) if done else None
        status["methods"][name] = {
            "complete": len(done),
            # what every trial held fixed besides the plan's task: a comparison trains with it too (``tuned``)
            "fixed": {group: methods[name].fixed[group] for group in ("learner", "parts")},
            "trials": [{"number": t.number, "state": t.state.name, "params": t.params,
                        "value": t.value if t.value is not None and math.isfinite(t.value) else None}
                       for t in study.trials],
            "best": None if best is None else {"number": best.number, "params": best.params, "value": best.value},
        }
    save_json(out / "tune.json", status)
    return status


def collect(plan: TunePlan, out: Path, dest: Path) -> list[str]:
    """Copy what a tuning needs to go on elsewhere, and its evidence, from ``out`` into ``dest``.

    Each method's journal (up to its last complete line: a trial being told may be mid-write), ``tune.json``
    of those journals, and every evaluated run's small files (:data:`biped.apps.sweep.TRIAL_FILES`, the
    evaluation's, ``machine.json``; no checkpoints). ``cp -r DEST/. OUT/`` on a new machine and the same
    ``biped tune`` goes on from there: a trial that was running starts again. Returns the runs copied.
    """
    from biped.apps.sweep import EVAL_FILES, TRIAL_FILES
    from biped.eval.machine import MACHINE_FILE

    copied = []
    for method in plan.methods:
        journal = out / method.name / "study.log"
        if not journal.is_file():
            continue
        text = journal.read_text()
        (dest / method.name).mkdir(parents=True, exist_ok=True)
        write_atomic(dest / method.name / "study.log", text[:text.rfind("\n") + 1])
        for run_dir in sorted((out / method.name).glob("t*-s*")):
            if not (run_dir / plan.evaluate.folder / "metrics.json").is_file():
                continue  # not evaluated yet: it trains again from its start where the folder is lost
            target = dest / method.name / run_dir.name
            for folder, files in (("", (*TRIAL_FILES, MACHINE_FILE)), (plan.evaluate.folder, EVAL_FILES)):
                (target / folder).mkdir(parents=True, exist_ok=True)
                for file in files:
                    if (run_dir / folder / file).is_file():
                        shutil.copyfile(run_dir / folder / file, target / folder / file)
            copied.append(f"{method.name}-{run_dir.name}")
    write_status(plan, dest, {m.name: _study(plan, m, dest) for m in plan.methods})
    return copied


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``biped tune``."""
    parser.add_argument("file", help="tune file (TOML: methods × search spaces; configs/tune/)")
    parser.add_argument("--out", default=None, help="tuning folder (default runs/tune/NAME)")
    parser.add_argument("--list", action="store_true", help="print each method's trials so far; run nothing")
    parser.add_argument("--collect", default=None, metavar="DEST",
                        help="copy the journals, tune.json and the evaluated runs' small files into DEST (to commit; "
                             "`cp -r DEST/. OUT/` goes on from there on another machine); run nothing")


def run(args: argparse.Namespace) -> int:
    """Run (or list) a tuning; print each method's best trial."""
    from biped.apps.tune_plan import read_tune

    plan = read_tune(args.file)
    out = Path(args.out or f"runs/tune/{plan.name}")
    if args.collect:
        copied = collect(plan, out, collect_destination(args.collect, out, "tuning"))
        print(f"{args.collect}: {len(copied)} evaluated runs ({', '.join(copied) or 'none yet'})")
        return 0
    out.mkdir(parents=True, exist_ok=True)
    if args.list:
        status = write_status(plan, out, {m.name: _study(plan, m, out) for m in plan.methods})
    else:
        status = run_tune(plan, out)
    for name, method in status["methods"].items():
        best = method["best"]
        print(f"{name}: {method['complete']} of {plan.trials} trials"
              + (f"; best {plan.objective} {best['value']:.4g} (trial {best['number']}): {best['params']}"
                 if best else ""))
    print(f"{out}/tune.json")
    return 0
