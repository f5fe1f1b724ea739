"""Co-simulation of FMI 2.0 co-simulation FMUs with fmpy: build, master, results, figures.

The one entry point for scripts is :func:`simulate` (or :class:`Simulation` to run
the same FMU instances many times); :func:`paper_system` is the paper's closed loop,
read from the scenario file ``cosim/scenarios/paper.toml``.
"""
from cosim.master import CosimError, Simulation, System, SystemDescriptionError, simulate
from cosim.paper import paper_system

__all__ = ["simulate", "Simulation", "System", "paper_system", "CosimError", "SystemDescriptionError"]
