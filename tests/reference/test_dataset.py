"""Reference dataset: round trip, reset API, and clear one-line errors for bad files."""

from __future__ import annotations

import argparse
import json
import shutil

import numpy as np
import pytest

from biped.core.robots import BUILTIN_ROBOT, get_robot
from reference import dataset as D
from reference.dataset import DatasetError, ReferenceDataset, load_dataset
from reference.generate import generate_dataset, load_or_generate


@pytest.fixture(scope="module")
def generated(tmp_path_factory):
    out = tmp_path_factory.mktemp("ref") / "tiny"
    ds = generate_dataset(n_goals=3, seed=0, out_dir=out, progress=False, robot=BUILTIN_ROBOT)
    return out, ds


def _copy(generated, tmp_path):
    src, _ = generated
    dst = tmp_path / "copy"
    shutil.copytree(src, dst)
    return dst


def _npz(d):
    """The dataset folder's arrays file (named by its hash in ``reference.json``)."""
    return d / json.loads((d / "reference.json").read_text())["npz_file"]


def _one_line_naming(exc: Exception, path) -> None:
    msg = str(exc)
    assert "\n" not in msg
    assert str(path) in msg


def test_round_trip(generated):
    out, ds = generated
    assert _npz(out).is_file() and (out / "reference.json").is_file()
    assert _npz(out).name == D.npz_name(json.loads((out / "reference.json").read_text())["npz_sha256"])
    loaded = load_dataset(out)
    assert set(loaded.arrays) == set(ds.arrays)
    for name, arr in ds.arrays.items():
        np.testing.assert_array_equal(loaded.arrays[name], arr, err_msg=name)
        assert loaded.arrays[name].dtype == arr.dtype
    assert loaded.n_trajectories == ds.n_trajectories == 3 - len(ds.meta["rejected"])
    assert loaded.n_samples == int(loaded.offsets[-1]) == len(loaded["t"])
    meta = loaded.meta
    assert meta["version"] == D.DATASET_VERSION and meta["robot_hash"] == D.robot_hash(get_robot(BUILTIN_ROBOT))
    assert meta["parameters"]["n_goals"] == 3 and meta["parameters"]["seed"] == 0
    for key in ("numpy", "placo", "pinocchio", "mujoco"):
        assert key in meta["packages"]
    assert 0.0 <= meta["validation"]["zmp_inside"] <= 1.0
    assert loaded.dt == pytest.approx(0.02)


def test_state_matches_trajectory(generated):
    _, ds = generated
    rng = np.random.default_rng(1)
    traj, tidx = ds.sample(rng, 64)
    assert traj.shape == tidx.shape == (64,)
    assert np.all(tidx < ds.lengths[traj])
    qpos, qvel = ds.state(traj, tidx)
    assert qpos.shape == (64, 17) and qvel.shape == (64, 16)
    np.testing.assert_allclose(np.linalg.norm(qpos[:, 3:7], axis=1), 1.0, atol=1e-12)
    one = ds.trajectory(int(traj[0]))
    np.testing.assert_allclose(qpos[0, 7:], one["q"][tidx[0]], atol=1e-6)
    np.testing.assert_allclose(qpos[0, :3], one["base_pos"][tidx[0]], atol=1e-6)
    q1, v1 = ds.state(int(traj[0]), int(tidx[0]))
    assert q1.shape == (17,) and v1.shape == (16,)
    np.testing.assert_allclose(q1, qpos[0])
    # the state of sample 0 of trajectory 0 equals the walk generator's MuJoCo layout
    from reference.footsteps import plan, sample_goals
    from reference.walk import WalkConfig, WalkGenerator

    goal_index = next(i for i in range(3) if i not in {r["index"] for r in ds.meta["rejected"]})
    walk = WalkGenerator(WalkConfig(robot=get_robot(BUILTIN_ROBOT))).generate(
        plan((0.0, 0.0, 0.0), sample_goals(3, seed=0)[goal_index]))
    q0, v0 = ds.state(0, 5)
    np.testing.assert_allclose(q0, walk.qpos()[5], atol=1e-5)
    np.testing.assert_allclose(v0, walk.qvel()[5], atol=1e-4)


def test_entry_and_upcoming_footsteps(generated):
    _, ds = generated
    one = ds.trajectory(0)
    steps, sides = ds.upcoming_footsteps(0, 0, n=2)
    np.testing.assert_allclose(steps, one["footsteps"][2:4], atol=1e-6)
    np.testing.assert_array_equal(sides, one["footstep_sides"][2:4])
    last = len(one["t"]) - 1
    steps, _ = ds.upcoming_footsteps(0, last, n=2)
    np.testing.assert_allclose(steps, np.repeat(one["footsteps"][-1:], 2, axis=0), atol=1e-6)
    e = ds.entry(0, 10)
    assert e.qpos.shape == (17,) and e.footsteps.shape == (2, 3) and e.command.shape == (3,)
    assert 0.0 <= e.phase < 30.0
    with pytest.raises(IndexError):
        ds.state(0, last + 1)


def test_weighted_sampling(generated):
    _, ds = generated
    w = np.zeros(ds.n_trajectories)
    w[-1] = 1.0
    traj, tidx = ds.sample(np.random.default_rng(0), 50, weights=w)
    assert np.all(traj == ds.n_trajectories - 1) and np.all(tidx < ds.lengths[-1])
    with pytest.raises(ValueError, match="weights"):
        ds.sample(np.random.default_rng(0), 5, weights=np.ones(ds.n_trajectories + 1))


def test_corrupt_npz(generated, tmp_path):
    d = _copy(generated, tmp_path)
    npz = _npz(d)
    npz.write_bytes(b"not a zip file at all" * 10)
    with pytest.raises(DatasetError, match="checksum") as info:
        load_dataset(d)
    _one_line_naming(info.value, npz)
    # without the checksum the zip reader reports it
    meta = json.loads((d / "reference.json").read_text())
    del meta["npz_sha256"]
    (d / "reference.json").write_text(json.dumps(meta))
    with pytest.raises(DatasetError, match="corrupt") as info:
        load_dataset(d)
    _one_line_naming(info.value, npz)


def test_corrupt_json(generated, tmp_path):
    d = _copy(generated, tmp_path)
    (d / "reference.json").write_text("{ this is not json")
    with pytest.raises(DatasetError, match="corrupt metadata") as info:
        load_dataset(d)
    _one_line_naming(info.value, d / "reference.json")


def test_version_mismatch(generated, tmp_path):
    d = _copy(generated, tmp_path)
    meta = json.loads((d / "reference.json").read_text())
    meta["version"] = D.DATASET_VERSION + 1
    (d / "reference.json").write_text(json.dumps(meta))
    with pytest.raises(DatasetError, match="version") as info:
        load_dataset(_npz(d))
    _one_line_naming(info.value, d / "reference.json")


def test_robot_hash_mismatch(generated, tmp_path):
    d = _copy(generated, tmp_path)
    meta = json.loads((d / "reference.json").read_text())
    meta["robot_hash"] = "0" * 64
    (d / "reference.json").write_text(json.dumps(meta))
    with pytest.raises(DatasetError, match="other model files") as info:
        load_dataset(d)
    _one_line_naming(info.value, d / "reference.json")
    assert load_dataset(d, check_robot=False).n_trajectories > 0


def test_another_robots_dataset_is_refused(generated, tmp_path):
    d = _copy(generated, tmp_path)
    with pytest.raises(DatasetError, match="made for robot 'mou_biped', not 'kid_biped'") as info:
        load_dataset(d, robot="kid_biped")
    _one_line_naming(info.value, d / "reference.json")
    meta = json.loads((d / "reference.json").read_text())
    meta["robot"] = "kid_biped"  # the kid's name on the built-in robot's 10-joint arrays
    meta["robot_hash"] = None
    (d / "reference.json").write_text(json.dumps(meta))
    with pytest.raises(DatasetError, match="made for robot 'kid_biped', not 'mou_biped'"):  # its recorded config's
        load_dataset(d)
    meta.pop("robot_config")  # the name alone: the kid's arrays are checked
    (d / "reference.json").write_text(json.dumps(meta))
    with pytest.raises(DatasetError, match=r"array 'q' has shape \(\d+, 10\), expected \(\d+, 12\)"):
        load_dataset(d)


def test_shape_mismatch(generated, tmp_path):
    _, ds = generated
    arrays = dict(ds.arrays)
    arrays["q"] = arrays["q"][:, :9]
    d = tmp_path / "bad_shape"
    D.save_dataset(ReferenceDataset(arrays, dict(ds.meta)), d)
    with pytest.raises(DatasetError, match="'q' has shape") as info:
        load_dataset(d)
    _one_line_naming(info.value, _npz(d))


def test_missing_dataset(tmp_path):
    with pytest.raises(DatasetError, match="not found") as info:
        load_dataset(tmp_path / "nowhere")
    _one_line_naming(info.value, tmp_path / "nowhere" / "reference.json")


def test_load_or_generate_reuses(generated):
    out, ds = generated
    again = load_or_generate(out, progress=False, robot=BUILTIN_ROBOT)
    assert again.meta["created"] == ds.meta["created"]


def test_the_progress_bar_stays_out_of_a_log(tmp_path, capsys):
    # stderr is captured here, not a terminal: a training's or a sweep's log gets no bar
    generate_dataset(n_goals=1, seed=0, out_dir=tmp_path, progress=True, workers=1, robot=BUILTIN_ROBOT)
    assert "reference walks" not in capsys.readouterr().err


def test_cli_glue(tmp_path, capsys):
    from biped.apps import reference as app

    parser = argparse.ArgumentParser()
    app.add_arguments(parser)
    args = parser.parse_args(["--goals", "2", "--seed", "3", "--out", str(tmp_path / "cli"), "--no-progress"])
    assert app.run(args) == 0
    out = capsys.readouterr().out
    assert f"wrote {tmp_path / 'cli'}" in out and "full-body" in out and "landing error" in out
    assert "contact forces realise" in out and "walks re-planned" in out
    assert load_dataset(tmp_path / "cli").meta["parameters"]["seed"] == 3
    # --audit: the targets' figures recomputed from the stored walks
    assert app.run(parser.parse_args(["--audit", str(tmp_path / "cli"), "--json"])) == 0
    audit = json.loads(capsys.readouterr().out)
    assert audit["walks"] == load_dataset(tmp_path / "cli").n_trajectories
    assert audit["stored_zmp_error_max"] < 1e-3 and audit["velocity_ratio_max"] <= 0.9 + 1e-6
    with pytest.raises(SystemExit):
        parser.parse_args(["--optimizer", "spline"])
    assert "invalid choice: 'spline'" in capsys.readouterr().err


@pytest.mark.parametrize("dt", [0, -0.02, float("inf"), float("nan"), "0.02", True, None])
def test_bad_dt_is_refused(generated, tmp_path, dt):
    d = _copy(generated, tmp_path)
    meta = json.loads((d / "reference.json").read_text())
    meta["dt"] = dt
    (d / "reference.json").write_text(json.dumps(meta))
    with pytest.raises(DatasetError, match="'dt' must be a finite number > 0") as info:
        load_dataset(d)
    _one_line_naming(info.value, d / "reference.json")


@pytest.mark.parametrize("value", [np.inf, np.nan])
def test_non_finite_arrays_are_refused(generated, tmp_path, value):
    d = _copy(generated, tmp_path)
    with np.load(_npz(d)) as npz:
        arrays = {k: npz[k] for k in npz.files}
    arrays["command"][3, 1] = value
    np.savez(_npz(d), **arrays)
    meta = json.loads((d / "reference.json").read_text())
    del meta["npz_sha256"]  # as if written by another tool: the arrays themselves are checked
    (d / "reference.json").write_text(json.dumps(meta))
    with pytest.raises(DatasetError, match="array 'command' holds NaN or inf") as info:
        load_dataset(d)
    _one_line_naming(info.value, _npz(d))


def _tamper(generated, tmp_path, edit):
    """A copy of the dataset with ``edit(arrays)`` applied and the checksum dropped (another tool wrote it)."""
    d = _copy(generated, tmp_path)
    with np.load(_npz(d)) as npz:
        arrays = {k: npz[k] for k in npz.files}
    edit(arrays)
    np.savez(_npz(d), **arrays)
    meta = json.loads((d / "reference.json").read_text())
    del meta["npz_sha256"]
    (d / "reference.json").write_text(json.dumps(meta))
    return d


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda a: a["foot_force"].__setitem__((0, 0, 2), -5.0), "pulls on the floor"),
        (lambda a: a["cop"].__setitem__((0, 0), a["feet_pos"][0, 0, :2] + 0.3), "off the sole"),
        (lambda a: a.__setitem__("feasible", a["feasible"].astype(np.int8)), "'feasible' must be bool"),
    ],
)
def test_dynamics_fields_are_checked(generated, tmp_path, edit, message):
    d = _tamper(generated, tmp_path, edit)
    with pytest.raises(DatasetError, match=message) as info:
        load_dataset(d)
    _one_line_naming(info.value, _npz(d))


def test_force_on_a_swinging_foot_is_refused(generated, tmp_path):
    def edit(a):
        k, side = np.argwhere(~a["contact"])[0]
        a["foot_force"][k, side, 2] = 10.0

    with pytest.raises(DatasetError, match="out of contact"):
        load_dataset(_tamper(generated, tmp_path, edit))


def test_resets_draw_only_feasible_samples(generated, tmp_path):
    """Mark all but a few samples infeasible: uniform and weighted draws land only on those."""
    keep = {}

    def edit(a):
        feasible = np.zeros_like(a["feasible"])
        feasible[a["offsets"][0] + 5] = feasible[a["offsets"][-2] + 7] = True
        keep["flat"] = np.flatnonzero(feasible)
        a["feasible"] = feasible

    ds = load_dataset(_tamper(generated, tmp_path, edit))
    traj, tidx = ds.sample(np.random.default_rng(0), 200)
    assert set(ds.offsets[traj] + tidx) == set(keep["flat"])
    w = np.zeros(ds.n_trajectories)
    w[-1] = 1.0
    traj, tidx = ds.sample(np.random.default_rng(0), 20, weights=w)
    assert np.all(ds.offsets[traj] + tidx == keep["flat"][-1])
    if ds.n_trajectories > 2:  # a middle walk has no feasible sample: weight on it is refused
        w = np.zeros(ds.n_trajectories)
        w[1] = 1.0
        with pytest.raises(ValueError, match="without a feasible sample"):
            ds.sample(np.random.default_rng(0), 5, weights=w)


def test_dynamics_fields_are_consistent(generated):
    """Stored forces hold the robot: their vertical sum is m (g + c̈_z) on feasible samples."""
    _, ds = generated
    from biped.core.constants import GRAVITY
    from biped.core.robots import get_robot

    mass = get_robot("mou_biped").kinematics().mass
    fz = ds["foot_force"][..., 2].sum(axis=1)
    feasible = ds["feasible"]
    assert feasible.mean() > 0.8
    # c̈_z by second differences of the stored CoM within each walk (interior samples)
    az = np.full(len(fz), np.nan)
    for i in range(ds.n_trajectories):
        a, b = ds.offsets[i], ds.offsets[i + 1]
        az[a + 1 : b - 1] = np.diff(ds["com"][a:b, 2].astype(np.float64), 2) / ds.dt**2
    sel = feasible & np.isfinite(az)
    np.testing.assert_allclose(fz[sel], mass * (GRAVITY + az[sel]), atol=0.02 * mass * GRAVITY)
    assert np.all(ds["foot_force"][~ds["contact"]] == 0.0)


def test_a_save_killed_between_its_files_leaves_the_previous_dataset(generated, tmp_path, monkeypatch):
    d = _copy(generated, tmp_path)
    before = load_dataset(d)
    changed = ReferenceDataset({k: v.copy() for k, v in before.arrays.items()}, dict(before.meta))
    changed.arrays["t"] = changed.arrays["t"] + 1.0  # other arrays: another hash, another file

    def killed(*args, **kwargs):
        raise KeyboardInterrupt  # the process dies after the new arrays are in place, before the json

    monkeypatch.setattr(D, "save_json", killed)
    with pytest.raises(KeyboardInterrupt):
        D.save_dataset(changed, d)
    monkeypatch.undo()
    again = load_dataset(d)  # the old json still names the old arrays, which are still there
    np.testing.assert_array_equal(again.arrays["t"], before.arrays["t"])
    D.save_dataset(changed, d)  # a save that completes switches both and removes what nothing names
    assert [p.name for p in d.glob("*.npz")] == [_npz(d).name]
    np.testing.assert_array_equal(load_dataset(d).arrays["t"], before.arrays["t"] + 1.0)


def test_a_dataset_from_before_the_hashed_name_still_loads(generated, tmp_path):
    d = _copy(generated, tmp_path)
    meta = json.loads((d / "reference.json").read_text())
    _npz(d).rename(d / "reference.npz")
    del meta["npz_file"]
    (d / "reference.json").write_text(json.dumps(meta))
    assert load_dataset(d).n_trajectories >= 1
    meta["npz_file"] = "../../etc/passwd"
    (d / "reference.json").write_text(json.dumps(meta))
    with pytest.raises(DatasetError, match="npz_file must be a plain name"):
        load_dataset(d)
