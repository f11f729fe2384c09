"""``python -m diskjet.bench``: run the benchmark suite (see :mod:`diskjet.bench`)."""
import sys

from . import main

sys.exit(main())
