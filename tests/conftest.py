"""Test-wide settings: no test sees a reference dataset the developer happened to generate, and no test
writes into the developer's cache (working URDFs of test robots, datasets)."""

import os

import pytest


@pytest.fixture(autouse=True, scope="session")
def _hermetic_cache(tmp_path_factory):
    # TaskConfig.reference_dataset = "auto" looks in these folders; keep them empty unless a test fills them.
    mp = pytest.MonkeyPatch()
    mp.setenv("BIPED_REFERENCE_DIR", str(tmp_path_factory.mktemp("no-reference")))
    mp.setenv("BIPED_CACHE_DIR", str(tmp_path_factory.mktemp("cache")))
    yield
    mp.undo()


#: What one test worker may take at its peak [bytes]: the whole suite in one process peaked at 3.4 GiB
#: (``VmHWM``, 2-core AMD EPYC), with a margin.
WORKER_BYTES = 4 * 1024**3


def pytest_xdist_auto_num_workers(config):
    """``pytest -n auto``: a worker per core this process may use, no more than the memory available holds."""
    from biped.core.cores import usable_cores
    from biped.core.memory import available_memory

    return max(1, min(usable_cores(), available_memory() // WORKER_BYTES))


def pytest_configure(config):
    """Under ``pytest -n N`` (pytest-xdist), worker ``k`` runs on core ``k mod cores`` alone, with its children.

    Each worker's torch updates, MuJoCo threads and subprocesses then see one core (``biped.core.cores``,
    ``learning.threads``): N workers on N cores share nothing, where unpinned each would start a thread per
    core and the threads of both would wait on each other.
    """
    worker = os.environ.get("PYTEST_XDIST_WORKER", "")
    if not worker.startswith("gw") or not hasattr(os, "sched_setaffinity"):
        return
    cores = sorted(os.sched_getaffinity(0))
    count = int(os.environ.get("PYTEST_XDIST_WORKER_COUNT", "1"))
    if count <= len(cores):
        os.sched_setaffinity(0, {cores[int(worker[2:]) % len(cores)]})
