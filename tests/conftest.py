"""Shared test helpers: the data directory next to the repository and the markers' skip logic.

Markers (registered in pyproject.toml):

- ``requires_shared_data`` (optionally with sub-paths: ``requires_shared_data("bmw_i3_tum")``): the real
  logs in ``../shared/data`` relative to the repository root;
- ``requires_chromium``: a Chromium (or Chrome) browser on PATH;
- ``requires_dask``: ``dask[distributed]``;
- ``slow``: runs by default; deselect with ``-m "not slow"``.

A test whose requirement is missing is skipped with a reason that says what is missing and where.
"""

from __future__ import annotations

import importlib.util
import os
import shutil
from pathlib import Path

import pytest

# the one-line notice of a kernel compile (evenergy._util.numba_cache) stays out of the standard error that
# the tests read (tests/cli/test_warmup.py checks the notice itself)
os.environ.setdefault("EVENERGY_QUIET_COMPILE", "1")

REPO_ROOT = Path(__file__).resolve().parents[1]
SHARED_DATA = REPO_ROOT.parent / "shared" / "data"
"""The real-world logs shared next to the repository (absent on most machines: their tests skip)."""

CHROMIUM_NAMES = ("chromium", "chromium-browser", "google-chrome")


def chromium() -> str | None:
    """The path of a Chromium-like browser on PATH, or None."""
    for name in CHROMIUM_NAMES:
        path = shutil.which(name)
        if path:
            return path
    return None


def has_dask() -> bool:
    return importlib.util.find_spec("dask") is not None and importlib.util.find_spec("distributed") is not None


def _missing_reason(item: pytest.Item) -> str | None:
    marker = item.get_closest_marker("requires_shared_data")
    if marker is not None:
        for path in [SHARED_DATA, *(SHARED_DATA / p for p in marker.args)]:
            if not path.exists():
                return f"shared data {path} is absent"
    if item.get_closest_marker("requires_chromium") is not None and chromium() is None:
        return "no Chromium installed (Debian package 'chromium'); .ci/run installs it"
    if item.get_closest_marker("requires_dask") is not None and not has_dask():
        return "the 'distributed' extra (dask[distributed]) is not installed"
    return None


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    for item in items:
        reason = _missing_reason(item)
        if reason is not None:
            item.add_marker(pytest.mark.skip(reason=reason))


@pytest.fixture(scope="session")
def shared_data() -> Path:
    """The shared data directory; skips the test where it is absent."""
    if not SHARED_DATA.is_dir():
        pytest.skip(f"shared data {SHARED_DATA} is absent")
    return SHARED_DATA


def pytest_terminal_summary(terminalreporter, exitstatus, config):
    """The fuzz suite's count of cases (tests/cli/test_fuzz_commands.py), when it ran."""
    import sys

    fuzz = next((m for name, m in sys.modules.items() if name.endswith("test_fuzz_commands")), None)
    cases = getattr(fuzz, "CASES", None)
    if not cases:
        return
    by_outcome: dict[str, int] = {}
    for (_, outcome), n in cases.items():
        by_outcome[outcome] = by_outcome.get(outcome, 0) + n
    parts = ", ".join(f"{n} {k}" for k, n in sorted(by_outcome.items()))
    seconds = getattr(fuzz, "SECONDS", [0.0])[0]
    terminalreporter.write_sep("-", "fuzz")
    terminalreporter.write_line(
        f"fuzz: {sum(cases.values())} cases over {len({c for c, _ in cases})} commands and faults ({parts}), "
        f"{seconds:.0f} s in the fuzz file"
    )
