"""The architecture page's table of state arrays is the registry of :mod:`diskjet.state`, row for row.

The table is written by hand (it is read more than it changes); this test
fails as soon as an array is added to, removed from or changed in
:data:`diskjet.state.REGISTRY` without the page.
"""
import re
from pathlib import Path

import numpy as np

from diskjet.state import REGISTRY

PAGE = Path(__file__).resolve().parents[1] / "docs" / "architecture.md"
SHAPES = {0: "(N,)", 3: "(N, 3)", -1: "(N, 3 S)"}


def table_rows():
    text = PAGE.read_text(encoding="utf-8")
    table = re.search(r"<!-- state-registry: begin -->\n(.*?)<!-- state-registry: end -->", text, re.S).group(1)
    rows = [[cell.strip() for cell in line.strip().strip("|").split("|")] for line in table.splitlines()
            if line.startswith("| `")]
    return {row[0].strip("`"): row[1:] for row in rows}


def test_every_registered_array_is_in_the_table_as_registered():
    rows = table_rows()
    assert list(rows) == list(REGISTRY), "the table lists other arrays (or in another order) than REGISTRY"
    for name, spec in REGISTRY.items():
        expected = [SHAPES[spec.columns], np.dtype(spec.dtype).name, spec.kind, spec.owner, spec.holds]
        assert rows[name] == expected, (name, rows[name], expected)
