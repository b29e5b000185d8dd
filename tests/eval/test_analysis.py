"""Evaluation end to end: traces, analysis, summary, scenarios, and the analyze/demo apps that write them."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np
import pytest

from biped.apps.analyze import add_arguments as add_analyze_arguments
from biped.apps.analyze import run as run_analyze
from biped.core.constants import GRAVITY
from biped.core.robots import BUILTIN_ROBOT, get_robot
from biped.core.zmp import support_ground_height
from biped.eval.analysis import analyze_trace, tracking_errors
from biped.eval.replay import pd_replay
from biped.eval.rollout import rollout_scenario
from biped.eval.scenarios import SCENARIOS, Scenario, get_scenario, training_scenario
from biped.eval.summary import METRIC_KEYS, summarize
from biped.eval.trace import Trace, reference_trace
from biped.model.mou_biped import design_spec, stand_trunk_height

# Measured on the planned walk of ``short_walk`` (and the demo's route): the centroidal ZMP from 50 Hz
# finite differences against placo's LIPM ZMP has an RMS of 4-5 cm and a median of 2-3 cm; the walk's own
# full-body ZMP is within 1 cm RMS of the plan. Without the ZMP correction pass the two full-body estimates
# agree within 1.2 cm RMS: the walk's from second differences of the stored q at 50 Hz, the analysis's from
# central differences of the stored velocity (itself a central difference: a 5-sample stencil, smoother).
CENTROIDAL_VS_PLANNED_RMS_TOL = 0.06
CENTROIDAL_VS_PLANNED_MEDIAN_TOL = 0.04
CENTROIDAL_VS_WALK_UNCORRECTED_RMS_TOL = 0.02


def _stand_qpos() -> np.ndarray:
    spec = design_spec()
    qpos = np.zeros(17)
    qpos[2] = stand_trunk_height(spec)
    qpos[3] = 1.0
    qpos[7:] = spec.nominal_q()
    return qpos


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="biped analyze")
    add_analyze_arguments(parser)
    return parser


@pytest.fixture(scope="module")
def short_walk():
    from reference.footsteps import plan
    from reference.walk import WalkConfig, generate_walk

    return generate_walk(plan((0.0, 0.0, 0.0), (0.6, 0.1, 0.2)), WalkConfig(robot=get_robot(BUILTIN_ROBOT)))


@pytest.fixture(scope="module")
def obs_dim() -> int:
    from biped.task.config import default_config
    from biped.task.walking import OmniWalkTask

    task = OmniWalkTask(default_config(BUILTIN_ROBOT, num_envs=1, nthread=1))
    dim = task.obs_dim
    task.close()
    return dim


@pytest.fixture(scope="module")
def random_policy(tmp_path_factory, obs_dim) -> Path:
    """A policy.onnx exported from an untrained PPO model, with a config.json like a run's."""
    from learning.export import export_onnx
    from learning.ppo import PPO

    folder = tmp_path_factory.mktemp("policy")
    export_onnx(PPO(obs_dim, 10, 1, device="cpu").export_policy(), obs_dim, folder / "policy.onnx")
    (folder / "config.json").write_text(json.dumps({"task": {"num_envs": 64, "episode_steps": 600}}))
    return folder


@pytest.fixture(scope="module")
def analyze_out(tmp_path_factory, random_policy) -> Path:
    """``biped analyze --policy ... --scenario switch`` on the random policy, with a fake run folder."""
    base = tmp_path_factory.mktemp("analyze")
    run = base / "run"
    run.mkdir()
    cols = ["samples", "wall_time", "episode/length", "episode/return", "reward/velocity_tracking",
            "reward/alive", "episode/vx_abs_err", "episode/vy_abs_err", "episode/wz_abs_err"]
    rows = [[32768 * (i + 1), 10.0 * (i + 1), 50 + i, 100 + 5 * i, 0.1, -0.01, 0.4, 0.3, 0.5] for i in range(4)]
    (run / "metrics.csv").write_text(",".join(cols) + "\n" + "\n".join(",".join(map(str, r)) for r in rows) + "\n")
    out = base / "out"
    args = _parser().parse_args(["--policy", str(random_policy), "--scenario", "switch", "--episodes", "2",
                                 "--steps", "240", "--out", str(out), "--run", str(run)])
    assert run_analyze(args) == 0
    return out


# ------------------------------------------------------------------------------ synthetic traces


def _synthetic_trace(qpos: np.ndarray, qvel: np.ndarray, dt: float, cop: np.ndarray | None = None) -> Trace:
    n = len(qpos)
    return Trace(name="synthetic", kind="kinematic", dt=dt, qpos=qpos, qvel=qvel, command=np.zeros((n, 3)),
                 gait_time=np.zeros(n), contact=np.ones((n, 2), dtype=bool), segment=np.zeros(n, dtype=np.int64),
                 p_world_cop=cop, robot=get_robot(BUILTIN_ROBOT))


def test_support_margins_of_known_zmp_path():
    """A ZMP walked sideways out of the double-support rectangle: inside share and margins known in closed form."""
    n = 101
    qpos = np.tile(_stand_qpos(), (n, 1))
    base = analyze_trace(_synthetic_trace(qpos, np.zeros((n, 16)), 0.02))
    feet = base.p_world_feet[0]
    half_l, half_w = np.array(design_spec().sole_size) / 2.0
    x_mid = feet[:, 0].mean()
    y_top = feet[0, 1] + half_w  # the left sole's outer edge bounds the polygon
    assert np.allclose(feet[:, 0], x_mid, atol=1e-9)  # stand pose: soles side by side, straight
    y = np.linspace(0.0, 0.3, n)
    cop = np.stack([np.full(n, x_mid), y], axis=1)
    a = analyze_trace(_synthetic_trace(qpos, np.zeros((n, 16)), 0.02, cop))
    # inside, the nearest edge is the top one or a sole's front/back edge; outside, the top edge
    to_top = y_top - y
    expected = np.where(to_top >= 0, np.minimum(to_top, half_l), to_top)
    assert np.allclose(a.margin_contact, expected, atol=1e-9)
    m = summarize([a])
    valid = expected[1:]  # sample 0 is the reset state, left out of every statistic
    assert m["zmp_source"] == "contact"
    assert m["zmp_inside_frac"] == pytest.approx(np.mean(valid >= -0.002))
    assert m["zmp_margin_p5"] == pytest.approx(np.percentile(valid, 5))
    assert m["zmp_margin_median"] == pytest.approx(np.median(valid))


def test_centroidal_zmp_of_a_rigid_sway():
    """The whole robot translated rigidly as x = A sin(ωt): ZMP = c − (c_z / g) c̈ exactly (no angular momentum)."""
    dt, A, omega = 0.02, 0.05, 2.0 * np.pi
    t = np.arange(0.0, 2.0, dt)
    qpos = np.tile(_stand_qpos(), (len(t), 1))
    qpos[:, 0] += A * np.sin(omega * t)
    qvel = np.zeros((len(t), 16))
    qvel[:, 0] = A * omega * np.cos(omega * t)
    a = analyze_trace(_synthetic_trace(qpos, qvel, dt))
    expected_x = a.com[:, 0] + a.com[:, 2] / GRAVITY * A * omega**2 * np.sin(omega * t)
    inner = slice(1, -1)  # the end samples use one-sided differences
    assert np.abs(a.zmp_centroidal[inner, 0] - expected_x[inner]).max() < 5e-4
    assert np.abs(a.zmp_centroidal[:, 1] - a.com[:, 1]).max() < 1e-9


def test_the_zmp_plane_is_the_ground_under_the_soles_that_carry_the_robot():
    h = np.array([[0.1, 0.3], [0.1, 0.3], [0.1, 0.3]])
    contact = np.array([[True, False], [True, True], [False, False]])
    np.testing.assert_allclose(support_ground_height(h, contact), [0.1, 0.2, 0.2])


def test_a_rigid_sway_two_metres_up_a_slope_is_measured_above_the_ground():
    """The same sway as above, raised to where a 5° slope's ground is, with that ground recorded."""
    dt, A, omega = 0.02, 0.05, 2.0 * np.pi
    t = np.arange(0.0, 2.0, dt)
    ground = 2.0 * np.tan(np.deg2rad(5.0))  # 17.5 cm under a robot 2 m up the slope
    qpos = np.tile(_stand_qpos(), (len(t), 1))
    qpos[:, 0] += 2.0 + A * np.sin(omega * t)
    qpos[:, 2] += ground
    qvel = np.zeros((len(t), 16))
    qvel[:, 0] = A * omega * np.cos(omega * t)
    trace = _synthetic_trace(qpos, qvel, dt)
    trace.sole_ground_z = np.full((len(t), 2), ground)
    a = analyze_trace(trace)
    flat = analyze_trace(_synthetic_trace(qpos - np.eye(17)[2] * ground, qvel, dt))
    np.testing.assert_allclose(a.foot_height, flat.foot_height, atol=1e-9)  # not 17.5 cm up
    expected_x = a.com[:, 0] + (a.com[:, 2] - ground) / GRAVITY * A * omega**2 * np.sin(omega * t)
    inner = slice(1, -1)
    assert np.abs(a.zmp_centroidal[inner, 0] - expected_x[inner]).max() < 5e-4
    np.testing.assert_allclose(a.zmp_centroidal, flat.zmp_centroidal, atol=1e-9)  # as on flat ground


# ------------------------------------------------------------------------------ MuJoCo rollouts


class _ZeroPolicy:
    """Holds the joint targets (zero increments): the stand keyframe stays commanded."""

    def __init__(self, obs_dim: int) -> None:
        self.obs_dim = obs_dim

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        return np.zeros((obs.shape[0], 10), dtype=np.float32)


def test_standing_contact_zmp_is_the_com_projection(obs_dim):
    stand = Scenario("stand", "stand still", segments=((0, (0.0, 0.0, 0.0)),))
    noise = {"reset_joint_noise": 0.0, "reset_velocity_noise": 0.0}
    trace = rollout_scenario(_ZeroPolicy(obs_dim), stand, episodes=1, steps=50, task_overrides=noise)[0]
    a = analyze_trace(trace)
    assert trace.falls == 0 and len(trace) == 51
    assert trace.contact[1:].all()
    # the reset puts the soles exactly on the floor (no force yet) and the robot settles for ~0.1 s:
    # compare over the second half of the 1 s hold (measured: 0.6 cm, the stand keeps a slow sway)
    err = np.linalg.norm(trace.p_world_cop - a.com[:, :2], axis=1)
    assert err[25:].max() < 0.01
    # MuJoCo's accelerations through Pinocchio's centroidal dynamics give the CoP itself (URDF == MJCF)
    assert np.nanmax(np.abs(a.zmp_exact[1:] - trace.p_world_cop[1:])) < 1e-6
    m = summarize([a])
    assert m["zmp_inside_frac"] == 1.0 and m["zmp_margin_p5"] > 0.03
    assert m["falls"] == 0 and m["touchdowns"] == 0


def test_tracking_errors_match_the_task():
    from biped.task.config import default_config
    from biped.task.walking import OmniWalkTask

    task = OmniWalkTask(default_config(BUILTIN_ROBOT, num_envs=2, nthread=1, seed=3))
    try:
        for _ in range(3):
            _, _, _, _, info = task.step(np.random.default_rng(0).uniform(-1, 1, (2, 10)))
        mine = tracking_errors(task.sim.qpos, task.sim.qvel, task.command)
        assert np.allclose(mine, info["tracking_abs_err"], atol=1e-12)
    finally:
        task.close()


def test_reference_walk_centroidal_vs_placo(short_walk):
    a = analyze_trace(reference_trace(short_walk))
    m = summarize([a])
    zmp = m["zmp"]
    d = np.linalg.norm(a.zmp_centroidal[1:] - short_walk.zmp_planned[1:], axis=1)
    assert zmp["centroidal_vs_planned_rms"] < CENTROIDAL_VS_PLANNED_RMS_TOL
    assert np.median(d) < CENTROIDAL_VS_PLANNED_MEDIAN_TOL
    assert m["zmp_source"] == "centroidal" and zmp["contact"] is None
    assert zmp["planned"]["inside_frac"] == 1.0
    assert m["zmp_inside_frac"] > 0.9
    # the kinematic replay lands exactly on the plan and lifts the feet as the gait function says
    swings = len(short_walk.footsteps) - 2
    assert m["touchdowns"] == swings
    assert m["footstep_err_median"] < 1e-3 and m["footstep_err_reference"] == "planned"
    assert m["foot_height_rms"] < 0.015
    assert m["swing_apex_left"] == pytest.approx(0.07, abs=0.005)
    assert math.isnan(m["sway_switch_over_straight"])


def test_reference_centroidal_matches_the_walk_generator(short_walk):
    """Without the ZMP correction pass, our 50 Hz centroidal ZMP equals reference.walk's full-body ZMP."""
    from reference.footsteps import plan
    from reference.walk import WalkConfig, generate_walk

    walk = generate_walk(plan((0.0, 0.0, 0.0), (0.6, 0.1, 0.2)),
                         WalkConfig(correction_iterations=0, robot=get_robot(BUILTIN_ROBOT)))
    m = summarize([analyze_trace(reference_trace(walk))])
    assert m["zmp"]["centroidal_vs_stored_rms"] < CENTROIDAL_VS_WALK_UNCORRECTED_RMS_TOL


def test_pd_tracking_contact_zmp(short_walk):
    trace, _ = pd_replay(short_walk)
    a = analyze_trace(trace)
    finite = np.all(np.isfinite(trace.p_world_cop), axis=1)
    assert finite[1:].mean() > 0.9
    assert np.abs(a.zmp_exact[finite] - trace.p_world_cop[finite]).max() < 1e-6
    m = summarize([a])
    assert m["zmp_source"] == "contact" and m["falls"] in (0, 1)
    assert m["zmp_inside_frac"] > 0.95  # a CoP is inside the polygon of the contacts by construction


# -------------------------------------------------------------------------------------- scenarios


def test_scenarios_are_named_and_seeded():
    ids = np.arange(3)
    for name in ("straight", "steer", "switch", "omni"):
        sc = get_scenario(name, robot=get_robot(BUILTIN_ROBOT))
        assert sc.schedule().shape == (600, 3)
    assert np.allclose(get_scenario("steer", robot=get_robot(BUILTIN_ROBOT)).schedule()[0], [0.5, 0.1, 0.1])
    sw = get_scenario("switch", robot=get_robot(BUILTIN_ROBOT)).schedule()
    assert np.allclose(sw[199], [0.5, 0, 0]) and np.allclose(sw[200], [0.5, 0, 0.4]) and np.allclose(sw[400], sw[0])
    omni = get_scenario("omni", seed=1, robot=get_robot(BUILTIN_ROBOT))
    first = omni.commands(ids, np.zeros(3), np.zeros(3))
    for seed, same in ((1, True), (2, False)):
        again = get_scenario("omni", seed=seed, robot=get_robot(BUILTIN_ROBOT)).commands(ids, np.zeros(3), np.zeros(3))
        assert np.allclose(first, again) == same
    assert not np.allclose(first[0], first[1])  # each env has its own schedule
    sched = omni.schedule()
    assert np.all(np.abs(sched) <= 0.5)
    changes = np.flatnonzero(np.any(np.diff(sched, axis=0) != 0, axis=1)) + 1
    assert changes.tolist() == [150, 300, 450]
    with pytest.raises(ValueError, match="unknown scenario 'zigzag'"):
        get_scenario("zigzag", robot=get_robot(BUILTIN_ROBOT))
    assert set(SCENARIOS) == {"straight", "steer", "switch", "omni", "footsteps", "training"}
    with pytest.raises(ValueError, match="needs the policy's task config"):
        get_scenario("training", robot=get_robot(BUILTIN_ROBOT))


def test_the_training_scenario_draws_in_the_policys_box_and_switches_as_it_trained():
    ids = np.arange(4)
    # §5.2 PPO: the degenerate box [0.5, 0, 0] is one fixed command, as `straight`, with no switches
    fixed = training_scenario((0.5, 0.0, 0.0), (0.5, 0.0, 0.0), 0, seed=3)
    straight = get_scenario("straight", robot=get_robot(BUILTIN_ROBOT))
    assert np.allclose(fixed.schedule(), straight.schedule()) and not fixed.has_switches
    # a box, a new command every 100 steps: piecewise constant on [0, 100), [100, 200), ..., inside the box
    low, high = (-0.2, 0.0, -0.5), (0.4, 0.1, 0.5)
    sc = training_scenario(low, high, 100, seed=3)
    sched = sc.schedule(env=1)
    changes = np.flatnonzero(np.any(np.diff(sched, axis=0) != 0, axis=1)) + 1
    assert changes.tolist() == [100, 200, 300, 400, 500] and sc.has_switches
    assert (sched >= low).all() and (sched <= high).all()
    assert np.allclose(sc.commands(ids, np.zeros(4), np.zeros(4)),
                       training_scenario(low, high, 100, seed=3).commands(ids, np.zeros(4), np.zeros(4)))
    # no resampling: one command per round, a new one in the next round
    once = training_scenario(low, high, 0, seed=3)
    assert len(np.unique(once.schedule(), axis=0)) == 1 and not np.allclose(once.schedule(0, 0), once.schedule(0, 1))
    assert once.as_dict()["command_range"] == [list(low), list(high)]
    for bad in [((0.5, 0, 0), (0.4, 0, 0), 0), ((0.0, 0.0), (0.1, 0.1), 0), ((0, 0, float("nan")), (0, 0, 1), 0),
                ((0, 0, 0), (0, 0, 0), -1), ((0, 0, 0), (0, 0, 0), 1.5)]:
        with pytest.raises(ValueError, match="training scenario: "):
            training_scenario(*bad)


def test_a_policy_is_evaluated_on_its_own_training_commands():
    from biped.core.constants import MODELS_DIR
    from biped.eval.evaluate import evaluate_policy

    policy = MODELS_DIR / "policies" / "omni-v2"
    trained = {"command_low": [0.3, 0.0, 0.0], "command_high": [0.3, 0.0, 0.0], "command_resample_steps": 0}
    metrics, _, sc = evaluate_policy(policy, "training", episodes=2, steps=20, task_overrides=trained)
    assert sc.name == "training" and np.allclose(sc.schedule(), [0.3, 0.0, 0.0])
    assert metrics["scenario"]["command_range"] == [[0.3, 0.0, 0.0], [0.3, 0.0, 0.0]]


def test_footstep_route_follower_reaches_the_goal():
    """A robot that tracked the commands perfectly ends at the route's goal, having passed the box."""
    from biped.core.frames import path_displacement
    from reference.footsteps import DEFAULT_CONFIG

    sc = get_scenario("footsteps", robot=get_robot(BUILTIN_ROBOT))
    route = sc.route
    assert route is not None and not route.walk.validation.failures()
    fs = route.footsteps
    assert route.grid.soles_free(fs[:, 0], fs[:, 1], fs[:, 2], DEFAULT_CONFIG.sole_length,
                                 DEFAULT_CONFIG.sole_width).all()
    assert not route.grid.soles_free(np.array([1.05]), np.array([0.0]), np.array([0.0]), 0.22, 0.11).any()
    p, yaw = np.zeros((1, 3)), np.zeros(1)
    for k in range(600):
        cmd = sc.commands(np.zeros(1, dtype=np.int64), np.zeros(1), np.array([k]), p, yaw)
        assert np.all(np.abs(cmd) <= 0.5 + 1e-12)
        dp, dyaw = path_displacement(cmd, np.array([0.02]))
        c, s = np.cos(yaw), np.sin(yaw)
        p[:, 0] += c * dp[:, 0] - s * dp[:, 1]
        p[:, 1] += s * dp[:, 0] + c * dp[:, 1]
        yaw += dyaw
    end = route.walk.base_pos[-1, :2]
    assert np.linalg.norm(p[0, :2] - end) < 0.05


# ------------------------------------------------------------------------------------ biped analyze


def test_metrics_json_schema(analyze_out):
    text = (analyze_out / "metrics.json").read_text()
    metrics = json.loads(text, parse_constant=lambda c: pytest.fail(f"non-JSON constant {c} in metrics.json"))
    for key in METRIC_KEYS:
        assert key in metrics, key
    assert metrics["episodes"] == 2 and isinstance(metrics["falls"], int)
    for key in ("vx_abs_err", "vy_abs_err", "wz_abs_err", "foot_height_rms"):
        assert isinstance(metrics[key], float) and metrics[key] >= 0.0
    assert 0.0 <= metrics["zmp_inside_frac"] <= 1.0
    # NaN is written as null: an untrained policy that never steps has no landings
    assert metrics["footstep_err_median"] is None or metrics["footstep_err_median"] >= 0.0
    assert metrics["sway_switch_over_straight"] is None or metrics["sway_switch_over_straight"] > 0.0
    assert metrics["zmp_source"] == "contact"
    assert metrics["scenario"]["name"] == "switch"
    assert metrics["zmp"]["exact_vs_contact_rms"] < 1e-5
    for name in ("report.md", "zmp_top_view.png", "zmp_time.png", "com.png", "foot_heights.png", "zmp_margins.png",
                 "sway.png", "training_samples.png", "training_wall_time.png"):
        assert (analyze_out / name).stat().st_size > 0, name
    report = (analyze_out / "report.md").read_text()
    assert "zmp_inside_frac" in report and "![com](com.png)" in report


def test_compare(analyze_out, tmp_path):
    out = tmp_path / "cmp"
    args = _parser().parse_args(["--compare", str(analyze_out), str(analyze_out.parent / "run"), "--out", str(out)])
    assert run_analyze(args) == 0
    table = (out / "compare.md").read_text()
    assert "| out | switch |" in table and "| run |" in table
    assert (out / "compare_training.png").is_file() and (out / "compare_analysis.png").is_file()
    assert (out / "compare_training_wall_time.png").is_file() and "time_to_walk_s" in table
    with pytest.raises(FileNotFoundError, match="neither a run folder"):
        run_analyze(_parser().parse_args(["--compare", str(tmp_path), "--out", str(out)]))


def test_time_to_walk_needs_long_episodes_and_stepping():
    from biped.viz.training import time_to_walk

    rows = 12
    cols = {"samples": np.arange(1, rows + 1) * 1000.0, "wall_time": np.arange(1, rows + 1) * 2.0,
            "episode/length": np.full(rows, 600.0), "reward/contact_phase": np.full(rows, 0.5)}
    # Standing still: full-length episodes, but the feet do not follow the gait: never walking.
    assert math.isnan(time_to_walk(cols)["time_to_walk_s"])
    cols["reward/contact_phase"][6:] = 0.9  # stepping from row 6: the 5-row mean first reaches 0.8 at row 9
    assert time_to_walk(cols) == {"samples_to_walk": 10000.0, "time_to_walk_s": 20.0}
    cols["episode/length"][:] = 300.0  # stepping but falling
    assert math.isnan(time_to_walk(cols)["samples_to_walk"])


def test_analyze_reference_dataset(tmp_path):
    from reference.generate import generate_dataset

    generate_dataset(n_goals=2, seed=0, out_dir=tmp_path / "ds", progress=False, robot=BUILTIN_ROBOT)
    out = tmp_path / "out"
    args = _parser().parse_args(["--reference", str(tmp_path / "ds"), "--episodes", "2", "--out", str(out),
                                 "--no-figures"])
    assert run_analyze(args) == 0
    m = json.loads((out / "metrics.json").read_text())
    assert m["episodes"] == 2 and m["zmp_source"] == "centroidal"
    assert m["zmp"]["planned"]["inside_frac"] > 0.99
    assert m["pd_replay"]["walks"] == 2 and m["falls"] == m["pd_replay"]["fell"]
    assert m["footstep_err_median"] < 1e-3


def test_bad_paths_and_incompatible_policy(tmp_path, obs_dim):
    from learning.export import export_onnx
    from learning.ppo import PPO

    parser = _parser()
    missing = tmp_path / "nope" / "policy.onnx"
    with pytest.raises(FileNotFoundError, match="policy file not found") as err:
        run_analyze(parser.parse_args(["--policy", str(missing), "--out", str(tmp_path / "o")]))
    assert "\n" not in str(err.value) and str(missing) in str(err.value)
    wrong = export_onnx(PPO(obs_dim + 3, 10, 1, device="cpu").export_policy(), obs_dim + 3, tmp_path / "w.onnx")
    with pytest.raises(ValueError, match=f"expects {obs_dim + 3} observations, the task gives {obs_dim}") as err:
        run_analyze(parser.parse_args(["--policy", str(wrong), "--steps", "5", "--out", str(tmp_path / "o")]))
    assert "\n" not in str(err.value)
    (tmp_path / "junk.onnx").write_text("not a model")
    with pytest.raises(ValueError, match="not a loadable ONNX policy"):
        run_analyze(parser.parse_args(["--policy", str(tmp_path / "junk.onnx"), "--out", str(tmp_path / "o")]))
    with pytest.raises(FileNotFoundError, match="no such reference dataset"):
        run_analyze(parser.parse_args(["--reference", str(tmp_path / "nods"), "--out", str(tmp_path / "o")]))
    (tmp_path / "empty").mkdir()
    with pytest.raises(ValueError, match="metadata not found"):
        run_analyze(parser.parse_args(["--reference", str(tmp_path / "empty"), "--out", str(tmp_path / "o")]))
    with pytest.raises(FileNotFoundError, match="not a run folder"):
        run_analyze(parser.parse_args(["--run", str(tmp_path), "--out", str(tmp_path / "o")]))
    with pytest.raises(ValueError, match="give --policy"):
        run_analyze(parser.parse_args([]))
    assert not (tmp_path / "o" / "metrics.json").exists()


def test_demo_arguments():
    from biped.apps.demo import add_arguments as add_demo_arguments
    from biped.apps.demo import run as run_demo
    from biped.core.constants import DEFAULT_POLICY, SHIPPED_POLICIES

    parser = argparse.ArgumentParser()
    add_demo_arguments(parser)
    args = parser.parse_args([])
    assert args.out == "runs/demo" and args.policy is None and args.robot is None and not args.no_video
    assert (SHIPPED_POLICIES["mou_biped"] / "policy.onnx") == DEFAULT_POLICY  # the default: the robot's shipped one
    with pytest.raises(SystemExit):
        parser.parse_args(["--policy-steps", "0"])
    with pytest.raises(FileNotFoundError, match="--policy runs/no-such-policy: no policy.onnx there"):
        run_demo(parser.parse_args(["--policy", "runs/no-such-policy"]))


def test_feedforward_replay_tracks_closer(short_walk):
    """PD + the reference's feed-forward torques and velocities tracks the joints more closely than PD alone."""
    _, pd = pd_replay(short_walk)
    trace, ff = pd_replay(short_walk, feedforward=True)
    assert ff.joint_rms < pd.joint_rms
    assert ff.survived_s >= pd.survived_s
    assert "feed-forward" in trace.name


def test_feedforward_replay_needs_the_torques(short_walk):
    fields = {k: getattr(short_walk, k) for k in ("command", "phase", "zmp_planned", "footsteps", "footstep_sides")}
    ref = dict(fields, contact=short_walk.contact)

    class NoTorques:  # a walk from before dataset version 2: no torque_ff
        dt = short_walk.dt
        robot = short_walk.robot

        def qpos(self):
            return short_walk.qpos()

        def qvel(self):
            return short_walk.qvel()

        def __getattr__(self, name):
            if name in ref:
                return ref[name]
            raise AttributeError(name)

    with pytest.raises(ValueError, match="torque_ff"):
        pd_replay(NoTorques(), feedforward=True)


def test_reference_overlay_of_a_walk_on_itself_is_zero(short_walk):
    from biped.eval.reference_overlay import reference_overlay

    a = analyze_trace(reference_trace(short_walk))
    r = reference_overlay(a, a)
    assert r["samples"] == len(short_walk) and r["com_rms"] == 0.0 and r["com_max"] == 0.0
    # a kinematic trace has no contacts: its centroidal ZMP against the walk's stored one (the two estimates)
    assert r["zmp_rms"] < CENTROIDAL_VS_WALK_UNCORRECTED_RMS_TOL
    b = analyze_trace(reference_trace(short_walk))
    b.trace.dt = 0.01
    with pytest.raises(ValueError, match="periods differ"):
        reference_overlay(a, b)
