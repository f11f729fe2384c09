"""The documentation's tutorials run as written: every ```python and ```bash block of each page, in order.

The blocks of one page share a namespace (like the cells of a notebook) and run
in a fresh directory.  ``bash`` blocks hold ``diskjet`` command lines, run
in-process through :func:`diskjet.cli.main` (exit status 0 expected).  Where a
page shows a full-size run, ``SHRINK`` lists the exact text the test replaces
to make it small; a replacement that no longer matches fails the test, so the
page and the test cannot drift apart silently.
"""
import re
import shlex
from pathlib import Path

import matplotlib
import numba
import pytest

from diskjet.cli import main

matplotlib.use("Agg")

DOCS = Path(__file__).resolve().parents[1] / "docs"
FENCE = re.compile(r"^```(python|bash)\n(.*?)^```\s*$", re.S | re.M)

#: page -> [(text on the page, what the test runs instead)]
SHRINK = {
    "quickstart.md": [("```bash\ndiskjet run\n```",
                       "```bash\ndiskjet run -q --set n_particles=600 --set 'run.t_end=\"0.3 yr\"' "
                       "--set run.n_snapshots=2\n```")],
    # the repository's dump, wherever the test runs
    "tutorials/phantom_disc_to_jet.md": [('Path("tests/data/phantom/disc_ic_1e4")',
                                          f"Path({str(DOCS.parent / 'tests/data/phantom/disc_ic_1e4')!r})")],
}

#: pages that need optional extras: page -> modules (the page's test skips without them)
REQUIRES = {"tutorials/phantom_disc_to_jet.md": ("sarracen", "yt")}

#: pages and whether they are slow (run with ``-m slow``)
PAGES = {
    "quickstart.md": False,
    "tutorials/disk_in_python.md": False,
    "tutorials/jets_and_magnetisation.md": False,
    "tutorials/shock_tube_and_sedov.md": False,
    "tutorials/orbits_with_rebound.md": False,
    "tutorials/parameter_study.md": False,
    "tutorials/phantom_disc_to_jet.md": False,
}


def blocks(text):
    """The (language, code) of every python and bash block of a Markdown page, in order."""
    return [(m.group(1), m.group(2)) for m in FENCE.finditer(text)]


def page_text(page):
    text = (DOCS / page).read_text(encoding="utf-8")
    for old, new in SHRINK.get(page, []):
        assert text.count(old) == 1, f"{page}: the text the test shrinks is gone or repeated: {old!r}"
        text = text.replace(old, new)
    return text


def run_page(page):
    namespace = {"__name__": "__tutorial__"}
    found = blocks(page_text(page))
    assert found, f"{page} has no python or bash block"
    for k, (language, code) in enumerate(found):
        if language == "python":
            exec(compile(code, f"{page}, block {k + 1}", "exec"), namespace)
            continue
        for line in code.splitlines():
            if not line.strip() or line.lstrip().startswith("#"):
                continue
            args = shlex.split(line, comments=True)
            assert args[0] == "diskjet", f"{page}, block {k + 1}: bash blocks hold diskjet commands, got {line!r}"
            assert main(args[1:]) == 0, f"{page}, block {k + 1}: {line!r} failed"


@pytest.fixture(autouse=True)
def one_thread(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    before = numba.get_num_threads()
    numba.set_num_threads(1)
    yield
    numba.set_num_threads(before)


@pytest.mark.parametrize("page", [pytest.param(p, marks=[pytest.mark.slow] if slow else [])
                                  for p, slow in PAGES.items()])
def test_tutorial_runs(page):
    for module in REQUIRES.get(page, ()):
        pytest.importorskip(module, reason=f'{page} needs the optional extras: pip install -e ".[phantom,yt]"')
    run_page(page)


def test_every_tutorial_page_is_tested():
    pages = {str(p.relative_to(DOCS)) for p in (DOCS / "tutorials").glob("*.md") if p.name != "index.md"}
    assert pages <= set(PAGES), f"tutorial pages without a test: {sorted(pages - set(PAGES))}"
