"""Test-wide settings: no test sees a reference dataset the developer happened to generate, and no test
writes into the developer's cache (working URDFs of test robots, datasets)."""

import pytest


@pytest.fixture(autouse=True, scope="session")
def _hermetic_cache(tmp_path_factory):
    # TaskConfig.reference_dataset = "auto" looks in these folders; keep them empty unless a test fills them.
    mp = pytest.MonkeyPatch()
    mp.setenv("BIPED_REFERENCE_DIR", str(tmp_path_factory.mktemp("no-reference")))
    mp.setenv("BIPED_CACHE_DIR", str(tmp_path_factory.mktemp("cache")))
    yield
    mp.undo()
