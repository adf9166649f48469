"""The ``rpm-casadi`` command line (see :func:`rpm_casadi.cli.main.main`)."""

from .main import main

__all__ = ["main"]
