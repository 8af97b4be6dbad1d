"""The installed package's version (a module of its own, so that any layer can record it)."""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("nlhinf")
except PackageNotFoundError:  # a source tree used in place
    __version__ = "0+unknown"
