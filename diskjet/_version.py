"""The installed version of diskjet (one place, so that modules need not import the package itself)."""
from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("diskjet")
except PackageNotFoundError:  # running from a source tree without installation
    __version__ = "0.1.0"
