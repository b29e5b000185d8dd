"""Test-wide settings: no test sees a reference dataset the developer happened to generate."""

import pytest


@pytest.fixture(autouse=True, scope="session")
def _hermetic_reference_dir(tmp_path_factory):
    # TaskConfig.reference_dataset = "auto" looks in this folder; keep it empty unless a test fills it.
    mp = pytest.MonkeyPatch()
    mp.setenv("BIPED_REFERENCE_DIR", str(tmp_path_factory.mktemp("no-reference")))
    yield
    mp.undo()
