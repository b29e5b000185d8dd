"""The engine names and the optional PyBullet extra: checked before any work, one line each (no PyBullet needed)."""

import subprocess
import sys

import pytest

from biped.core.robots import BUILTIN_ROBOT
from biped.sim.engines import ENGINES, check_engine
from biped.sim.optional import PYBULLET_MISSING, EngineUnavailable, import_pybullet
from biped.task.config import default_config


@pytest.mark.parametrize("bad", ["bogus", "", "MuJoCo", None, 3])
def test_an_unknown_engine_is_one_line(bad):
    with pytest.raises(ValueError, match="unknown physics engine") as err:
        check_engine(bad)
    assert "\n" not in str(err.value) and "mujoco, pybullet" in str(err.value)


def test_the_task_checks_its_engine():
    assert default_config(BUILTIN_ROBOT).engine == ENGINES[0] == "mujoco"
    with pytest.raises(ValueError, match="unknown physics engine"):
        default_config(BUILTIN_ROBOT, engine="bullet")
    dr = {"enabled": True, "trunk_com_offset": 0.02}
    with pytest.raises(ValueError, match="trunk_com_offset"):
        default_config(BUILTIN_ROBOT, engine="pybullet", domain_randomization=dr)


def test_without_pybullet_it_says_how_to_get_it(monkeypatch):
    monkeypatch.setitem(sys.modules, "pybullet", None)  # an import of it now fails as if it were not installed
    with pytest.raises(EngineUnavailable) as err:
        import_pybullet()
    assert str(err.value) == PYBULLET_MISSING
    assert "pip install -e '.[sim2sim]'" in PYBULLET_MISSING and "\n" not in PYBULLET_MISSING


def test_the_cli_without_pybullet_is_one_line():
    code = ("import sys; sys.modules['pybullet'] = None; from biped.apps.cli import main; "
            "sys.exit(main(['stress', '--engine', 'pybullet', '--episodes', '1', '--steps', '1']))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=False)
    assert out.returncode == 2
    assert out.stderr.strip() == f"biped stress: error: {PYBULLET_MISSING}"


def test_the_cli_refuses_an_unknown_engine_in_one_line():
    out = subprocess.run([sys.executable, "-m", "biped", "stress", "--engine", "bullet", "--episodes", "1"],
                         capture_output=True, text=True, check=False)
    assert out.returncode == 2
    assert out.stderr.strip() == "biped stress: error: unknown physics engine 'bullet'; known: mujoco, pybullet"


def test_nothing_imports_pybullet_until_an_engine_is_made():
    code = ("import sys; import biped.apps.stress, biped.task.walking, biped.eval.stress; "
            "print('pybullet' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
