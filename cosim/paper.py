"""The paper's closed loop (Yang et al. 2022, Section 4) as a co-simulation system.

The system itself is data: the shipped scenario file ``cosim/scenarios/paper.toml``.
"""
from pathlib import Path


def paper_system(fmu_dir, controller_fmu="ANSFTSMC.fmu", parameters=None, record=None):
    """The Section 4 loop: PaperTrajectory -> controller -> TwoLinkArm, paper defaults everywhere.

    Parameters
    ----------
    fmu_dir : path
        Folder with the built FMUs.
    controller_fmu : str
        File name of the controller FMU in ``fmu_dir`` (``ANSFTSMC.fmu``, ``NSTSMC.fmu``, ``NSFTSMC.fmu``).
    parameters : dict, optional
        {component: {variable: value}} (the paper scenario itself needs none).
    record : list of str, optional
        Variables to record (default: every output).
    """
    from cosim.scenario import load_scenario

    scenario = load_scenario("paper", build_dir=fmu_dir, overrides=parameters,
                             controller=Path(controller_fmu).stem)
    if record is not None:
        scenario.system.record = list(record)
    return scenario.system
