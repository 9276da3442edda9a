"""The package version, in one place (reports, caches and pair logs record it)."""

__version__ = "0.1.0"
