"""Benchmark-only models: the project's FMUs with a ``step`` that does nothing.

Same variables, same FMI plumbing, no physics: co-simulating these measures
the cost of the FMI calls alone (the "floor" of ``bench/bench.py``).
"""
from fmu_controller.ansftsmc_fmu import ANSFTSMC
from fmu_controller.paper_trajectory import PaperTrajectory
from fmu_plant.two_link_arm import TwoLinkArm


class ANSFTSMCFloor(ANSFTSMC):
    """ANSFTSMC's interface, no law."""

    def step(self, t, h):
        pass


class TwoLinkArmFloor(TwoLinkArm):
    """TwoLinkArm's interface, no dynamics."""

    def step(self, t, h):
        pass


class PaperTrajectoryFloor(PaperTrajectory):
    """PaperTrajectory's interface, no trajectory."""

    def step(self, t, h):
        pass
