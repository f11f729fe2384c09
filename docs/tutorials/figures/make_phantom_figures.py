"""Make the figures of ``docs/tutorials/phantom_disc_to_jet.md`` by running the page as written.

Usage (from anywhere; needs ``pip install -e ".[phantom,yt]"``)::

    python docs/tutorials/figures/make_phantom_figures.py

The page's ``python`` blocks run in order in a temporary directory (the dump's
relative path taken from the repository root), and the PNGs they write are
copied next to this script.
"""
import os
import re
import shutil
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[2]
PAGE = HERE.parent / "phantom_disc_to_jet.md"
DUMP = 'Path("tests/data/phantom/disc_ic_1e4")'
#: file the page writes -> figure of the page
FIGURES = {"phantom-jet/column_density_40au.png": "phantom_column_density.png",
           "phantom-jet/sarracen.png": "phantom_sarracen.png",
           "phantom-jet/yt_slice.png": "phantom_yt_slice.png"}


def main():
    text = PAGE.read_text(encoding="utf-8").replace(DUMP, f"Path({str(ROOT / 'tests/data/phantom/disc_ic_1e4')!r})")
    blocks = re.findall(r"^```python\n(.*?)^```\s*$", text, re.S | re.M)
    namespace = {"__name__": "__tutorial__"}
    with tempfile.TemporaryDirectory() as work:
        os.chdir(work)
        for k, code in enumerate(blocks):
            exec(compile(code, f"{PAGE.name}, block {k + 1}", "exec"), namespace)
        for written, figure in FIGURES.items():
            shutil.copy(written, HERE / figure)
            print(f"wrote {HERE / figure}")


if __name__ == "__main__":
    import matplotlib

    matplotlib.use("Agg")
    main()
