"""The package version, in one place (``afsmc_gym.__version__``, the generated pages, ``pyproject.toml`` reads it)."""

__version__ = "0.6.0"
