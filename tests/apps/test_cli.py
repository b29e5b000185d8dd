"""The biped command line: only working subcommands are listed, and the model check runs."""

import json
import subprocess
import sys

import pytest

from biped.apps.cli import _COMMANDS, build_parser, main


def test_help_lists_registered_commands(capsys):
    parser = build_parser()
    text = parser.format_help()
    assert "model" in text


def test_model_check_json(capsys):
    assert main(["model", "--seconds", "2", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert abs(out["facts"]["total_mass"] - 30.0) < 1e-9
    assert out["stand"]["fell_at"] is None


def test_console_script_entry_point():
    result = subprocess.run([sys.executable, "-m", "biped", "--help"], capture_output=True, text=True, check=False)
    assert result.returncode == 0 and "model" in result.stdout


def test_bench_env_reports_the_physics_rate_it_ran(capsys):
    args = ["bench", "env", "--envs", "2", "--steps", "3", "--rounds", "1", "--threads", "1", "--json"]
    assert main(args) == 0
    default = json.loads(capsys.readouterr().out)["per_num_envs"]["2"]
    assert default["physics_dt"] == 0.004 and default["substeps"] == 5
    assert main([*args, "--task", '{"physics_dt": 0.002}']) == 0
    paper = json.loads(capsys.readouterr().out)["per_num_envs"]["2"]
    assert paper["physics_dt"] == 0.002 and paper["substeps"] == 10
    assert paper["raw_samples_per_s"] > 0 and paper["env_samples_per_s"] > 0
    assert main([*args, "--task", '{"physics_dt": 0.003}']) == 2
    assert "does not divide" in capsys.readouterr().err


@pytest.mark.parametrize("command", sorted(_COMMANDS))
def test_every_commands_help_loads_no_simulator_solver_or_learner(command):
    """``biped COMMAND --help`` reads its arguments only (an event, not a clock: what got imported)."""
    heavy = ("torch", "mujoco", "pinocchio", "placo", "casadi", "qpsolvers", "onnxruntime", "matplotlib", "optuna",
             "ray", "scipy.spatial")
    code = (f"import sys; from biped.apps.cli import build_parser; build_parser([sys.argv[1]]); "
            f"print(' '.join(m for m in {heavy!r} if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code, command], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""


def test_reference_reports_the_size_of_the_files_it_wrote(tmp_path, capsys):
    out = tmp_path / "ds"
    assert main(["reference", "--goals", "1", "--seed", "3", "--workers", "1", "--no-progress", "--out", str(out)]) == 0
    first = capsys.readouterr().out.splitlines()[0]
    written = sum(f.stat().st_size for f in out.iterdir())  # reference.json and the arrays it names
    assert f"{written / 1e6:.1f} MB)" in first and written > 50_000, first
