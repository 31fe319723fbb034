"""Every pytest session here (tests/, scenarios/, benchmarks/) runs with loc-twin's pytest plugin
(scenario files as tests, docs/pytest.md), which also sets the harness's thread policy (one
thread per numeric library pool, harness/threads.py)."""

import os
import shutil
import tempfile

# loc-twin's pytest plugin, for a checkout that is not pip-installed (installed, its pytest11
# entry point of the same name loads it and this line does nothing)
pytest_plugins = ["harness.pytest_plugin"]

_CACHE_ENV = "LOC_TWIN_CACHE_DIR"  # stack.maps.disk_cache.CACHE_ENV
_session_cache: str | None = None


def pytest_configure(config):
    """Precomputed tables are cached on disk by default (stack/maps/disk_cache.py, under the
    user's cache folder): a test session caches them in a folder of its own, removed at the
    end, so the suite never writes to the user's home. Set before any test runs, so the
    processes tests start (the CLI, sweep workers) inherit it."""
    global _session_cache
    _session_cache = tempfile.mkdtemp(prefix="loc_twin_test_cache_")
    os.environ[_CACHE_ENV] = _session_cache


def pytest_unconfigure(config):
    if _session_cache is not None:
        shutil.rmtree(_session_cache, ignore_errors=True)
