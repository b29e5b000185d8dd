"""Training on the real task: episodes reach the parts, CLPPO resumes bit-identically, train/play CLI."""

import dataclasses
import json

import numpy as np
import pytest
import torch

from biped.apps.cli import main
from biped.apps.train_settings import TrainSettings
from biped.apps.training import build_runner, keep_saved_config
from biped.core.robots import BUILTIN_ROBOT
from biped.task.config import default_config
from biped.task.vec_env import TaskEnv
from biped.task.walking import OmniWalkTask
from learning.checkpoint import latest_checkpoint, load_checkpoint, load_weights
from learning.networks import native_bf16_matmul


def test_task_env_reports_episodes_with_levels():
    env = TaskEnv(OmniWalkTask(default_config(BUILTIN_ROBOT, num_envs=4, nthread=1, episode_steps=3)), num_levels=6)
    env.set_reset_request(lambda ids: {"level": np.full(len(ids), 1)})
    env.reset()
    for _ in range(3):
        obs, reward, term, trunc, info = env.step(np.zeros((4, 10)))
    episodes = info["episodes"]
    assert episodes["level"].tolist() == [1, 1, 1, 1] and episodes["length"].tolist() == [3, 3, 3, 3]
    assert set(episodes) >= {"return", "completed", "vx_abs_err", "vy_abs_err", "wz_abs_err", "env_ids"}
    # level 1 of 6 commands at most 2/6 of the range on every axis
    assert np.all(np.abs(env.task.command) <= np.asarray(env.task.cfg.command_high) * 2 / 6 + 1e-9)
    env.task.close()


def _weights(runner):
    return torch.cat([p.detach().flatten() for p in runner.learner.model.parameters()])


def _straight_and_resumed(settings, tmp_path):
    """4 iterations in one go, and 2 + a fresh process's resume + 2: ``(runner, env)`` of each, and the first env."""
    straight, env_a = build_runner(settings(4 * 32), tmp_path / "a", progress=False)
    straight.train()
    first, env_b = build_runner(settings(2 * 32), tmp_path / "b", progress=False)
    first.train()
    second, env_c = build_runner(settings(4 * 32), tmp_path / "b", progress=False)
    second.load(latest_checkpoint(tmp_path / "b"))
    second.train()
    return (straight, env_a), (second, env_c), env_b


def test_clppo_resume_on_the_task_is_bit_identical(tmp_path):
    def settings(total):
        return TrainSettings(algo="clppo", total_samples=total, num_envs=4, seed=3,
                             learner={"num_steps": 8, "epochs": 1, "num_minibatches": 1},
                             task={"nthread": 1, "reference_dataset": None}, checkpoint_every=1)
    (straight, env_a), (second, env_c), env_b = _straight_and_resumed(settings, tmp_path)
    assert torch.equal(_weights(straight), _weights(second))
    np.testing.assert_array_equal(env_a.task.sim.state, env_c.task.sim.state)
    assert straight.parts[0].state_dict()["level"] == second.parts[0].state_dict()["level"]
    for env in (env_a, env_b, env_c):
        env.task.close()


def test_train_cli_writes_run_folder_and_resumes(tmp_path, capsys):
    out = tmp_path / "run"
    args = ["train", "--algo", "ppo", "--steps", "64", "--envs", "4", "--rollout", "8", "--out", str(out),
            "--no-progress", "--task", '{"nthread": 1, "reference_dataset": null}']
    assert main(args) == 0
    # it says where it writes and where the curves are
    said = capsys.readouterr().err
    assert f"train: ppo, 64 samples, into {out} (metrics.csv, checkpoints/; curves: tensorboard --logdir" in said
    for name in ("config.json", "metrics.csv", "policy.onnx", "summary.json"):
        assert (out / name).is_file(), name
    assert json.loads((out / "summary.json").read_text())["onnx_max_abs_diff"] <= 1e-5
    config = json.loads((out / "config.json").read_text())
    assert config["learner"]["critic_dtype"] == "auto"
    assert config["critic_hidden_dtype"] == ("bfloat16" if native_bf16_matmul() else "float32")
    fp32 = tmp_path / "fp32"
    assert main([*args[:-5], "--out", str(fp32), *args[-3:], "--learner", '{"critic_dtype": "float32"}']) == 0
    assert json.loads((fp32 / "config.json").read_text())["critic_hidden_dtype"] == "float32"
    header = (out / "metrics.csv").read_text().splitlines()[0].split(",")
    assert {f"reward/{t}" for t in default_config(BUILTIN_ROBOT).reward_scales} <= set(header)
    capsys.readouterr()
    assert main(["train", "--resume", str(out), "--steps", "128", "--no-progress"]) == 0
    resumed = capsys.readouterr().err
    assert f"resume: continuing from {out}/checkpoints/ckpt_000002_0000000064.pt (64 of 128 samples" in resumed
    rows = (out / "metrics.csv").read_text().splitlines()
    assert len(rows) == 1 + 4  # header + 4 iterations, 2 of them after the resume
    starts = json.loads((out / "machine.json").read_text())["starts"]  # the machine, at the start and the resume
    assert len(starts) == 2 and all(s["raw_samples_per_s"] > 0 and s["num_envs"] == 4 for s in starts)
    assert main(["train", "--resume", str(out), "--steps", "1024", "--wall-time", "1e-9", "--no-progress"]) == 0
    assert "done (wall-time budget spent): 128 samples" in capsys.readouterr().out  # nothing left of the budget
    assert json.loads((out / "config.json").read_text())["settings"]["max_wall_time"] == 1e-9
    assert len(json.loads((out / "machine.json").read_text())["starts"]) == 2  # a spent budget trains nothing
    with pytest.raises(SystemExit) as exit_:
        main(["train", "--resume", str(out), "--wall-time", "nan"])
    assert exit_.value.code == 2 and "--wall-time: must be finite, got nan" in capsys.readouterr().err
    assert main(args) == 2  # the run exists: refuse to overwrite it
    assert "already exists" in capsys.readouterr().err
    video = tmp_path / "play.mp4"
    play = ["play", "--policy", str(out), "--video", str(video), "--steps", "20", "--command", "0.3", "0", "0"]
    assert main(play) == 0
    assert video.stat().st_size > 1000 and "falls" in capsys.readouterr().out
    assert main(["play", "--policy", str(tmp_path / "missing.onnx")]) == 2
    shipped = tmp_path / "shipped"
    assert main(["ship", str(out), "--out", str(shipped)]) == 0
    weights = load_weights(shipped / "policy.pt")
    checkpoint = load_checkpoint(latest_checkpoint(out))
    assert weights["samples"] == 128 and set(weights["algo"]) == {"model"}
    for key, value in checkpoint["algo"]["model"].items():
        assert torch.equal(weights["algo"]["model"][key], value), key
    assert (shipped / "policy.onnx").read_bytes() == (out / "policy.onnx").read_bytes()
    assert main(["play", "--policy", str(shipped), "--video", str(video), "--steps", "5"]) == 0
    assert main(["ship", str(tmp_path / "nothing"), "--out", str(shipped)]) == 2
    assert "not a training run" in capsys.readouterr().err


def test_resume_keeps_the_runs_own_config_where_defaults_changed(tmp_path, capsys):
    out = tmp_path / "run"
    args = ["train", "--algo", "ppo", "--steps", "64", "--envs", "4", "--rollout", "8", "--out", str(out),
            "--no-progress", "--task", '{"nthread": 1, "reference_dataset": null}']
    assert main(args) == 0
    # as if the run had started under other defaults (an older version of the toolkit)
    config = json.loads((out / "config.json").read_text())
    config["learner"]["epochs"], config["task"]["action_scale"] = 3, 0.05
    config["learner"].pop("critic_dtype")  # an option the older version did not have: today's default
    (out / "config.json").write_text(json.dumps(config))
    capsys.readouterr()
    assert main(["train", "--resume", str(out), "--steps", "128", "--no-progress"]) == 0
    assert "keeping this run's learner.epochs, task.action_scale (today's defaults differ)" in capsys.readouterr().err
    resumed = json.loads((out / "config.json").read_text())
    assert resumed["learner"]["epochs"] == 3 and resumed["task"]["action_scale"] == 0.05
    assert resumed["settings"]["learner"] == {"num_steps": 8, "epochs": 3}
    assert resumed["learner"]["critic_dtype"] == "auto"
    assert len((out / "metrics.csv").read_text().splitlines()) == 1 + 4


def test_a_curriculum_run_gates_on_mean_action_envs_by_default_and_an_older_run_keeps_its_zero(tmp_path):
    task = {"nthread": 1, "reference_dataset": None}
    clppo = TrainSettings(algo="clppo", total_samples=64, num_envs=16, task=task)
    runner, env = build_runner(clppo, tmp_path / "a", progress=False)
    assert runner.learner.mean_action_envs == 2  # 16 // 8, derived from the run's size
    env.task.close()
    chosen = dataclasses.replace(clppo, learner={"mean_action_envs": 5})
    runner, env = build_runner(chosen, tmp_path / "b", progress=False)
    assert runner.learner.mean_action_envs == 5  # an override replaces the derived value
    env.task.close()
    pinned, names = keep_saved_config(clppo, {"learner": {"mean_action_envs": 0}})
    assert pinned.learner == {"mean_action_envs": 0} and names == ["learner.mean_action_envs"]
    ppo = dataclasses.replace(clppo, algo="ppo")
    assert keep_saved_config(ppo, {"learner": {"mean_action_envs": 0}})[1] == []


def test_init_from_takes_weights_and_optimiser_but_starts_fresh(tmp_path):
    from learning.checkpoint import CheckpointError

    task = {"nthread": 1, "reference_dataset": None}
    source = TrainSettings(algo="ppo", total_samples=64, num_envs=4, task=task, learner={"num_steps": 8})
    runner, env = build_runner(source, tmp_path / "a", progress=False)
    runner.train()
    env.task.close()
    trained = {k: v.clone() for k, v in runner.learner.model.state_dict().items()}
    fine = TrainSettings(algo="ppo", total_samples=64, num_envs=4, task={**task, "max_path_lag": 0.1},
                         learner={"num_steps": 8}, seed=1, init_from=str(tmp_path / "a"))
    other, env = build_runner(fine, tmp_path / "b", progress=False)
    assert not all(torch.equal(trained[k], v) for k, v in other.learner.model.state_dict().items())
    other.init_from(tmp_path / "a")
    for key, value in other.learner.model.state_dict().items():
        assert torch.equal(trained[key], value), key
    assert other.samples == 0 and other.iteration == 0
    assert env.task.cfg.max_path_lag == 0.1
    with pytest.raises(CheckpointError, match="algorithm 'ppo', not 'sac'"):
        ours, env_ours = build_runner(TrainSettings(algo="ours", total_samples=64, num_envs=4, task=task,
                                              learner={"num_steps": 8}), tmp_path / "c", progress=False)
        env_ours.task.close()
        ours.init_from(tmp_path / "a")
    with pytest.raises(CheckpointError, match="no checkpoint to start from"):
        other.init_from(tmp_path)
    env.task.close()


def test_async_update_on_the_task_resumes_bit_identically_and_is_refused_where_absent(tmp_path, capsys):
    def settings(total):
        return TrainSettings(algo="ppo", total_samples=total, num_envs=4, seed=3,
                             learner={"num_steps": 8, "epochs": 1, "num_minibatches": 1, "async_update": True},
                             task={"nthread": 1, "reference_dataset": None}, checkpoint_every=1)
    (straight, env_a), (second, env_c), env_b = _straight_and_resumed(settings, tmp_path)
    assert torch.equal(_weights(straight), _weights(second))
    np.testing.assert_array_equal(env_a.task.sim.state, env_c.task.sim.state)
    for env in (env_a, env_b, env_c):
        env.task.close()
    assert main(["train", "--algo", "ours", "--async-update", "--steps", "8", "--no-progress"]) == 2
    assert "only the PPO-based algorithms" in capsys.readouterr().err
    assert main(["train", "--resume", str(tmp_path / "b"), "--async-update"]) == 2
    assert "--async-update cannot change it" in capsys.readouterr().err


def test_train_cli_rejects_bad_config_key(capsys):
    assert main(["train", "--task", '{"num_env": 3}', "--steps", "8", "--no-progress"]) == 2
    assert "unknown key 'num_env'" in capsys.readouterr().err


def test_start_bank_with_and_without_dataset(tmp_path):
    from reference.generate import generate_dataset

    task = OmniWalkTask(default_config(BUILTIN_ROBOT, num_envs=3, nthread=1))
    env = TaskEnv(task)
    assert env.num_initial_states == 5 and env.bank.labels[0] == "stand/phase0"  # a standing start per phase bin
    assert env.initial_state_grid == ((1, 5), ("motion", "phase"))
    env.set_reset_request(lambda ids: {"start_index": np.array([0, 2, 4])[: len(ids)]})
    env.reset()
    np.testing.assert_allclose(task.gait_time, [0.0, 12.0, 24.0])
    task.close()
    folder = tmp_path / "ref"
    generate_dataset(n_goals=4, seed=1, out_dir=folder, progress=False, robot=BUILTIN_ROBOT)
    task = OmniWalkTask(default_config(BUILTIN_ROBOT, num_envs=3, nthread=1, reference_dataset=str(folder)))
    env = TaskEnv(task)
    assert len(env.bank) == 7 * 5 and env.initial_state_grid == ((7, 5), ("motion", "phase"))
    cell = int(np.flatnonzero(env.bank._sizes)[0])  # a non-empty reference cell
    env.set_reset_request(lambda ids: {"start_index": np.full(len(ids), cell), "perturbation": np.zeros(len(ids))})
    env.reset()
    motion, phase_bin = env.bank.labels[cell].split("/phase")
    assert motion in ("forward", "backward", "left", "right", "turn_left", "turn_right")
    bin_of = np.minimum(task.gait_time % 30 * 5 // 30, 4)
    assert np.all(bin_of == int(phase_bin))  # the starts come from the chosen phase bin
    obs, *_ , info = env.step(np.zeros((3, 10)))
    task.close()


def _learner_weights(runner):
    module = runner.learner.model if hasattr(runner.learner, "model") else None
    params = module.parameters() if module is not None else [
        p for m in (runner.learner.actor, runner.learner.critic) for p in m.parameters()]
    return torch.cat([p.detach().flatten() for p in params])


@pytest.mark.parametrize("algo", ["ours", "mppo"])
def test_composed_algorithms_resume_bit_identically(tmp_path, algo):
    learner = {"num_steps": 8}
    learner.update({"batch_size": 16, "warmup_steps": 8, "utd_ratio": 0.5} if algo == "ours"
                   else {"epochs": 1, "num_minibatches": 1})

    def settings(total, seed=5):
        return TrainSettings(algo=algo, total_samples=total, num_envs=4, seed=seed, learner=learner,
                             task={"nthread": 1, "episode_steps": 12, "reference_dataset": None},
                             checkpoint_every=1)
    (straight, env_a), (second, env_c), env_b = _straight_and_resumed(settings, tmp_path)
    other, env_d = build_runner(settings(4 * 32, seed=6), tmp_path / "c", progress=False)
    other.train()
    assert torch.equal(_learner_weights(straight), _learner_weights(second))
    assert not torch.equal(_learner_weights(straight), _learner_weights(other))
    parts_a = {p.name: p for p in straight.parts}
    parts_c = {p.name: p for p in second.parts}
    np.testing.assert_array_equal(parts_a["init_state"].probabilities(), parts_c["init_state"].probabilities())
    if algo == "ours":
        assert straight.learner.alpha == second.learner.alpha
        a, c = straight.learner.state_dict()["replay"], second.learner.state_dict()["replay"]
        assert a.keys() == c.keys()
    for env in (env_a, env_b, env_c, env_d):
        env.task.close()


def test_ablation_flags_reach_the_learner(tmp_path):
    from learning.registry import ablate, get_algorithm

    spec, overrides = ablate(get_algorithm("ours"), {"no_replay": True, "no_init_agent": True, "fixed_entropy": 0.2})
    assert spec.parts == ("curriculum",) and overrides == {"replay": "uniform", "fixed_alpha": 0.2}
    assert spec.name == "ours-no-replay-no-init-agent-fixed-entropy"
    with pytest.raises(ValueError, match="entropy-regularised learner only"):
        ablate(get_algorithm("ppo"), {"no_replay": True})
    with pytest.raises(ValueError, match="unknown ablation"):
        ablate(get_algorithm("ours"), {"no_repaly": True})


@pytest.mark.parametrize("algo", ["ppo", "ours"])
def test_env_groups_pipeline_equals_the_groups_stepped_in_turn_and_resumes(tmp_path, algo):
    learner = {"num_steps": 8}
    learner.update({"batch_size": 16, "warmup_steps": 4, "utd_ratio": 0.5} if algo == "ours"
                   else {"epochs": 1, "num_minibatches": 1})

    def settings(total):
        return TrainSettings(algo=algo, total_samples=total, num_envs=5, seed=2, learner=learner, env_groups=2,
                             task={"nthread": 2, "episode_steps": 12, "reference_dataset": None},
                             checkpoint_every=1)

    serial, env_s = build_runner(settings(4 * 40), tmp_path / "serial", progress=False)
    env_s.background_physics = False
    serial.train()
    (straight, env_a), (second, env_c), env_b = _straight_and_resumed(
        lambda total: settings(total // 32 * 40), tmp_path)
    for runner, env in ((straight, env_a), (second, env_c)):
        assert runner.samples == serial.samples == 4 * 40
        assert torch.equal(_learner_weights(runner), _learner_weights(serial))
        np.testing.assert_array_equal(env.task.sim.state, env_s.task.sim.state)
    plain, env_p = build_runner(dataclasses.replace(settings(4 * 40), env_groups=1), tmp_path / "plain",
                                progress=False)
    plain.train()  # one group draws resets and normaliser updates in another order: another run
    assert not torch.equal(_learner_weights(plain), _learner_weights(serial))
    for env in (env_s, env_a, env_b, env_c, env_p):
        env.task.close()


def test_init_from_a_shipped_weights_file_takes_its_networks(tmp_path):
    from biped.core.constants import POLICY_DIR
    from learning.checkpoint import load_weights

    # the shipped policy's own observation (its history and privileged critic): a fine-tune of it on its task
    shipped_task = {k: v for k, v in json.loads((POLICY_DIR / "config.json").read_text())["task"].items()
                    if k in ("observation", "observation_history", "critic_observation")}
    settings = TrainSettings(algo="ppo", total_samples=64, num_envs=2,
                             task={**shipped_task, "nthread": 1, "reference_dataset": None}, learner={"num_steps": 8})
    runner, env = build_runner(settings, tmp_path / "ft", progress=False)
    runner.init_from(POLICY_DIR / "policy.pt")
    shipped = load_weights(POLICY_DIR / "policy.pt")["algo"]["model"]
    for key, value in runner.learner.model.state_dict().items():
        assert torch.equal(shipped[key].to(value.dtype), value), key
    env.task.close()


def test_a_run_with_the_symmetry_loss_ships(tmp_path, capsys):
    task = json.dumps({"nthread": 1, "reference_dataset": None})
    assert main(["train", "--steps", "16", "--envs", "2", "--rollout", "8", "--out", str(tmp_path / "sym"), "--task",
                 task, "--learner", '{"symmetry_coef": 0.5}', "--no-progress"]) == 0
    metrics = (tmp_path / "sym" / "metrics.csv").read_text().splitlines()
    assert "loss/symmetry" in metrics[0].split(",")
    assert main(["ship", str(tmp_path / "sym"), "--out", str(tmp_path / "policy")]) == 0
    assert (tmp_path / "policy" / "policy.onnx").is_file()


def test_part_settings_reach_the_parts_are_recorded_and_checked(tmp_path, capsys):
    out = tmp_path / "run"
    parts = '{"init_state": {"min_entropy": 0.5, "credit": "shared"}, "curriculum": {"threshold": 0.7}}'
    args = ["train", "--algo", "ours", "--steps", "64", "--envs", "4", "--rollout", "8", "--out", str(out),
            "--no-progress", "--task", '{"nthread": 1, "reference_dataset": null, "episode_steps": 12}',
            "--learner", '{"batch_size": 16, "warmup_steps": 8, "utd_ratio": 0.5}', "--parts", parts]
    assert main(args) == 0
    config = json.loads((out / "config.json").read_text())
    assert config["parts"]["init_state"]["min_entropy"] == 0.5 and config["parts"]["init_state"]["seed"] == 1
    assert config["parts"]["curriculum"]["threshold"] == 0.7 and config["parts"]["curriculum"]["sigma"] == 1.5
    # a resume rebuilds the same parts from the run's settings
    assert main(["train", "--resume", str(out), "--steps", "96", "--no-progress"]) == 0
    assert json.loads((out / "config.json").read_text())["parts"] == config["parts"]
    for bad, message in [('{"init_state": {"min_entropy": 2}}', "InitStateConfig.min_entropy must be in [0, 1]"),
                         ('{"init_state": {"floor": 1}}', "parts.init_state: unknown key 'floor'"),
                         ('{"curriculum": {"threshold": "high"}}', "parts.curriculum.threshold"),
                         ('{"replay": {}}', "parts: unknown part 'replay'")]:
        capsys.readouterr()
        assert main(["train", "--algo", "ours", "--steps", "8", "--no-progress", "--parts", bad]) == 2
        err = capsys.readouterr().err
        assert message in err and err.count("\n") == 1
    assert main(["train", "--algo", "ppo", "--steps", "8", "--no-progress", "--parts", parts]) == 2
    assert "parts.init_state: ppo has no init_state part" in capsys.readouterr().err


def test_a_run_from_before_the_parts_were_recorded_keeps_its_initial_state_agent(tmp_path, capsys):
    out = tmp_path / "run"
    args = ["train", "--algo", "mppo", "--steps", "64", "--envs", "4", "--rollout", "8", "--out", str(out),
            "--no-progress", "--task", '{"nthread": 1, "reference_dataset": null, "episode_steps": 12}',
            "--learner", '{"epochs": 1, "num_minibatches": 1}']
    assert main(args) == 0
    config = json.loads((out / "config.json").read_text())
    del config["parts"]  # as an older version of the toolkit wrote it
    (out / "config.json").write_text(json.dumps(config))
    capsys.readouterr()
    assert main(["train", "--resume", str(out), "--steps", "96", "--no-progress"]) == 0
    assert "parts.init_state.credit, parts.init_state.min_entropy" in capsys.readouterr().err
    resumed = json.loads((out / "config.json").read_text())["parts"]["init_state"]
    assert resumed["credit"] == "shared" and resumed["min_entropy"] == 0.0


def test_the_symmetry_loss_is_refused_for_a_robot_that_is_not_mirror_symmetric(tmp_path, capsys):
    from tests.core.legs_urdf import leg_urdf, legs_toml, write_legs

    path = write_legs(tmp_path, leg_urdf(right_mass=0.5), legs_toml())
    task = json.dumps({"nthread": 1, "reference_dataset": None, "robot": str(path)})
    assert main(["train", "--steps", "16", "--envs", "2", "--rollout", "8", "--out", str(tmp_path / "run"), "--task",
                 task, "--learner", '{"symmetry_coef": 0.5}', "--no-progress"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "needs a mirror-symmetric robot" in err[0] and "knee_pitch joints move bodies" in err[0]
