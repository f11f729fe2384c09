"""The stress suite: each case runs short in the default test run and full with ``pytest -m stress``.

Every case is parametrised over ``size``: ``short`` (unmarked: small N, a few
seconds) and ``full`` (marked ``stress``, which the default run deselects).
Cases record what they measured with the ``stress_report`` fixture; the
numbers are printed at the end of the run and, with
``DISKJET_STRESS_REPORT=path.json``, written to a file (docs/reliability.md
quotes them).
"""
import json
import os
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))

SIZES = [pytest.param("short", id="short"), pytest.param("full", id="full", marks=pytest.mark.stress)]

_RESULTS = []


@pytest.fixture
def stress_report(request):
    """``stress_report(**numbers)`` records measured numbers under the test's id."""

    def record(**numbers):
        _RESULTS.append({"case": request.node.nodeid.split("::", 1)[-1],
                         **{k: (float(v) if isinstance(v, (int, float)) else v) for k, v in numbers.items()}})

    return record


def pytest_terminal_summary(terminalreporter):
    if not _RESULTS:
        return
    terminalreporter.section("stress results")
    for entry in _RESULTS:
        numbers = ", ".join(f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}"
                            for k, v in entry.items() if k != "case")
        terminalreporter.write_line(f"{entry['case']}: {numbers}")
    path = os.environ.get("DISKJET_STRESS_REPORT")
    if path:
        Path(path).write_text(json.dumps(_RESULTS, indent=1) + "\n")
