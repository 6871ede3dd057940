"""ffntsm: an experiment runner for fast fixed-time nonsingular terminal sliding-mode control.

The package reproduces and extends the simulations of the FFNTSM paper (see README.md).
Data flows one way: ``cli`` -> ``runner`` -> ``simulate`` / ``report`` -> plants and
controllers -> the pure math in ``core`` and ``bounds``.
"""

__version__ = "0.1.0"
