"""Co-simulation of FMI 2.0 co-simulation FMUs with fmpy: build, master, results, figures.

The one entry point for scripts is :func:`simulate`; :func:`paper_system`
describes the paper's closed loop as data.
"""
from cosim.master import CosimError, System, SystemDescriptionError, simulate
from cosim.paper import paper_system

__all__ = ["simulate", "System", "paper_system", "CosimError", "SystemDescriptionError"]
