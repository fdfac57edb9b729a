"""fricq: measure friction in electro-mechanical positioning systems from their logs, and
fight it."""

__version__ = "0.1.0"

__all__ = ["__version__"]
