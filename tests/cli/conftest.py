"""The fuzz suite's count of cases, printed in the terminal summary."""

from __future__ import annotations

import sys
import time

_START = time.monotonic()


def pytest_terminal_summary(terminalreporter, exitstatus, config):
    fuzz = sys.modules.get("test_fuzz_commands") or next(
        (m for name, m in sys.modules.items() if name.endswith("test_fuzz_commands")), None
    )
    cases = getattr(fuzz, "CASES", None)
    if not cases:
        return
    total = sum(cases.values())
    by_outcome: dict[str, int] = {}
    commands = set()
    for (command, outcome), n in cases.items():
        by_outcome[outcome] = by_outcome.get(outcome, 0) + n
        commands.add(command)
    parts = ", ".join(f"{n} {k}" for k, n in sorted(by_outcome.items()))
    terminalreporter.write_sep("-", "fuzz")
    terminalreporter.write_line(
        f"fuzz: {total} cases over {len(commands)} commands and faults ({parts}) in {time.monotonic() - _START:.0f} s"
    )
