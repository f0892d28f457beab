"""The version of scone-py (the package metadata's, pyproject.toml)."""
__version__ = "0.1.0"
