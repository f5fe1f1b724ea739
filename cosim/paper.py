"""The paper's closed loop (Yang et al. 2022, Section 4) as a co-simulation system (data only)."""
from pathlib import Path

from cosim.master import System

JOINTS = (1, 2)


def controller_connections(controller="controller", plant="plant", reference="reference"):
    """The connections of a controller FMU with the project's controller interface."""
    connections = []
    for i in JOINTS:
        for signal in ("q_ref", "dq_ref", "ddq_ref"):
            connections.append((f"{reference}.{signal}[{i}]", f"{controller}.{signal}[{i}]"))
        connections.append((f"{plant}.q[{i}]", f"{controller}.q[{i}]"))
        connections.append((f"{plant}.dq[{i}]", f"{controller}.dq[{i}]"))
        connections.append((f"{controller}.tau[{i}]", f"{plant}.tau[{i}]"))
    return connections


def paper_system(fmu_dir, controller_fmu="ANSFTSMC.fmu", parameters=None, record=None):
    """The Section 4 loop: PaperTrajectory -> controller -> TwoLinkArm, paper defaults everywhere.

    Parameters
    ----------
    fmu_dir : path
        Folder with the built FMUs.
    controller_fmu : str
        File name of the controller FMU in ``fmu_dir``.
    parameters : dict, optional
        {component: {variable: value}} (the paper scenario itself needs none).
    record : list of str, optional
        Variables to record (default: every output).
    """
    fmu_dir = Path(fmu_dir)
    return System(
        components={"controller": fmu_dir / controller_fmu, "plant": fmu_dir / "TwoLinkArm.fmu",
                    "reference": fmu_dir / "PaperTrajectory.fmu"},
        connections=controller_connections(),
        parameters=parameters or {},
        # sampled controller without delay: it reads q(t_k) and the reference at t_k, then the
        # arm integrates [t_k, t_k + h] under tau_k; the reference steps last.
        order=["controller", "plant", "reference"],
        record=record,
    )
