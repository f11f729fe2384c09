"""The validation gallery: every figure the page shows exists, is small, and the script that makes them runs."""
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

GALLERY = Path(__file__).resolve().parents[1] / "docs" / "gallery"
SCRIPT = GALLERY / "make_gallery.py"
LIMIT = 200 * 1024  # bytes per committed PNG


def figures_of_the_script():
    return set(re.findall(r'_save\(fig, outdir / "([\w]+\.png)"\)', SCRIPT.read_text(encoding="utf-8")))


def test_every_figure_is_made_shown_and_small():
    made = figures_of_the_script()
    shown = set(re.findall(r"\]\(([\w]+\.png)\)", (GALLERY / "index.md").read_text(encoding="utf-8")))
    assert len(made) == 8 and made == shown, (made, shown)
    for name in made:
        path = GALLERY / name
        assert path.is_file(), f"{name}: run python docs/gallery/make_gallery.py"
        assert path.stat().st_size < LIMIT, f"{name} is {path.stat().st_size / 1024:.0f} kB"


@pytest.mark.slow
def test_gallery_script_runs(tmp_path):
    env = dict(os.environ, NUMBA_NUM_THREADS="1", MPLBACKEND="Agg")
    result = subprocess.run([sys.executable, str(SCRIPT), str(tmp_path), "--quick"], env=env, capture_output=True,
                            text=True, timeout=1200)
    assert result.returncode == 0, result.stdout + result.stderr
    for name in figures_of_the_script():
        assert (tmp_path / name).stat().st_size < LIMIT, name
