"""hrt_gui: identification and learning control for hydraulic high-rate testing machines.

The package implements the method of "Learning Control Strategies for High-Rate Materials
Testing Machines" (the paper in ``shared/seed``). Everything outside :mod:`hrt_gui.gui` is
free of Qt so that it runs headless, in tests and from the ``hrt`` command.
"""

__version__ = "0.1.0"

__all__ = ["__version__"]
