"""The biped command line: only working subcommands are listed, and the model check runs."""

import json
import subprocess
import sys

from biped.cli import build_parser, main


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
