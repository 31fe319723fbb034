"""Every pytest session here (tests/, scenarios/, benchmarks/) runs with loc-twin's pytest plugin
(scenario files as tests, docs/pytest.md), which also sets the harness's thread policy (one
thread per numeric library pool, harness/threads.py).

Under pytest-xdist (`-n 2 --dist loadgroup`, the README's test line) the workers share the
controller's table cache folder, and each file's items run on one worker (its module and
session fixtures built once) unless an item names its group (`@pytest.mark.xdist_group(...)`)."""

import os
import shutil
import tempfile

import pytest

# loc-twin's pytest plugin, for a checkout that is not pip-installed (installed, its pytest11
# entry point of the same name loads it and this line does nothing)
pytest_plugins = ["harness.pytest_plugin"]

_CACHE_ENV = "LOC_TWIN_CACHE_DIR"  # stack.maps.disk_cache.CACHE_ENV
_WORKER_CACHE = "loc_twin_cache_dir"  # the controller's folder, handed to each xdist worker
_WORKER_GROUPS = "loc_twin_loadgroup"  # the controller's --dist is loadgroup (a worker's own is reset)
_session_cache: str | None = None


def pytest_configure(config):
    """Precomputed tables are cached on disk by default (stack/maps/disk_cache.py, under the
    user's cache folder): a test session caches them in a folder of its own, removed at the
    end, so the suite never writes to the user's home. Set before any test runs, so the
    processes tests start (the CLI, sweep workers) inherit it. An xdist worker uses its
    controller's folder (writes are atomic and files named by content, so workers may share
    it: a table one builds, the other loads) and leaves its removal to the controller."""
    global _session_cache
    given = getattr(config, "workerinput", {}).get(_WORKER_CACHE)
    if given:
        os.environ[_CACHE_ENV] = given
        return
    _session_cache = tempfile.mkdtemp(prefix="loc_twin_test_cache_")
    os.environ[_CACHE_ENV] = _session_cache


@pytest.hookimpl(optionalhook=True)
def pytest_configure_node(node):
    """xdist: each worker gets the controller's cache folder and whether it groups items."""
    node.workerinput[_WORKER_CACHE] = _session_cache
    node.workerinput[_WORKER_GROUPS] = node.config.getoption("dist", "no") == "loadgroup"


@pytest.hookimpl(tryfirst=True)
def pytest_collection_modifyitems(config, items):
    """Under `--dist loadgroup`, an item without an xdist_group mark is in its file's group:
    a file runs on one worker, as `--dist loadfile` does, while a test that shares a run
    with a scenario item (the plugin's run_scenario(share=True)) names that scenario file's
    group, e.g. xdist_group("scenarios/NAME.yaml"), and runs before it on its worker."""
    if not getattr(config, "workerinput", {}).get(_WORKER_GROUPS):
        return  # only an xdist worker collects for the scheduler
    for item in items:
        if item.get_closest_marker("xdist_group") is None:
            item.add_marker(pytest.mark.xdist_group(item.nodeid.split("::", 1)[0]))


def pytest_unconfigure(config):
    if _session_cache is not None:
        shutil.rmtree(_session_cache, ignore_errors=True)
