"""Writing a cross-check tree: fmus/2.0/cs/<platform>/<tool>/<version>/<Model>/ with its files."""
import platform as _platform
import shutil
from pathlib import Path

from cosim.cross_check.tables import CrossCheckError, Experiment, FMI_TYPE, FMI_VERSION, PLATFORMS, README, _number

# ---- the tree -------------------------------------------------------------------------------

def current_platform():
    """The cross-check platform name of this machine (linux64, win64, darwin64, ...)."""
    bits = "64" if _platform.architecture()[0] == "64bit" else "32"
    system = _platform.system()
    return {"Linux": "linux", "Windows": "win", "Darwin": "darwin"}.get(system, system.lower()) + bits


def model_folder(out, model, tool, version, platform=None):
    """The folder of ``model`` in the tree under ``out``."""
    return Path(out) / "fmus" / FMI_VERSION / FMI_TYPE / (platform or current_platform()) / tool / version / model


def fmucheck_command(entry, platform=None):
    """The FMI Compliance Checker command for the entry's folder (run there)."""
    e, m = entry.experiment, entry.model
    inputs = f" -i {m}_in.csv" if entry.inputs is not None else ""
    return (f'"${{FMUCHECK:-fmuCheck.{platform or current_platform()}}}" -k cs -n 0 -h {_number(e.step_size)}'
            f" -s {_number(e.stop_time)}{inputs} -o {m}_cc.csv -e {m}_cc.log {m}.fmu")


def _run_time_needs(md):
    """What the FMU of model description ``md`` needs at run time, as its model description says."""
    needs_tool = md.coSimulation is not None and md.coSimulation.needsExecutionTool
    return [f"Needs at run time: needsExecutionTool=\"{'true' if needs_tool else 'false'}\" (see the description above)."]


def readme_text(entry, tool, version, platform, needs=_run_time_needs, check_command=None):
    """The ReadMe.txt of ``entry``: ``needs(md)`` gives the lines on what it needs at run time,
    ``check_command`` the command that checks the whole tree (None: not named)."""
    from cosim.system import model_description
    md = model_description(entry.fmu)
    e, m = entry.experiment, entry.model
    lines = [f"{m} - FMI {md.fmiVersion} co-simulation FMU, {platform}, exported by {tool} {version}", "",
             f"Model name: {md.modelName}", f"Description: {md.description or ''}",
             f"Generation tool: {md.generationTool or tool}", f"GUID: {md.guid}",
             "FMI version: 2.0", "FMI type: Co-Simulation", f"Platform: {platform}", "",
             *needs(md), "",
             f"Experiment ({m}_ref.opt): StartTime {_number(e.start_time)} s, StopTime {_number(e.stop_time)} s,"
             f" fixed communication step StepSize {_number(e.step_size)} s"
             + (" (a binary fraction: t_k = StartTime + k*StepSize is exact in floating point, whether an importer"
                " multiplies or adds the step)" if e.time_grid_is_exact() else "")
             + "; RelTol is not used (fixed-step FMU).", ""]
    if entry.inputs is not None:
        lines += [f"Inputs ({m}_in.csv): {', '.join(entry.inputs.names[1:])};",
                  f"  {entry.inputs_source}.",
                  "  One row per communication point t_k = StartTime + k*StepSize and no duplicated time, so an",
                  "  importer that sets the inputs at t_k, by linear interpolation or by holding the last row,",
                  "  gets each row's value exactly. The FMU holds every input over [t_k, t_k + StepSize].",
                  ""]
    else:
        lines += ["Inputs: none.", ""]
    lines += [f"Reference ({m}_ref.csv): {', '.join(entry.reference.names[1:])} at every communication point;",
              f"  {entry.reference_source}.", "",
              "Reproduce with FMPy (the communication step is output_interval; step_size alone is not used",
              "for co-simulation):",
              f"  fmpy.simulate_fmu('{m}.fmu', start_time={_number(e.start_time)}, stop_time={_number(e.stop_time)},",
              f"      output_interval={_number(e.step_size)}"
              + (f", input=fmpy.util.read_csv('{m}_in.csv')" if entry.inputs is not None else "")
              + f", output={entry.reference.names[1:]!r})",
              f"Reproduce with the FMI Compliance Checker (writes {m}_cc.csv; see {m}_cc.sh):",
              f"  {fmucheck_command(entry, platform)}",
              *([f"Check everything: {check_command} <the folder holding fmus/>"] if check_command else []), ""]
    return "\n".join(lines)


def write_tree(out, entries, tool, version, platform=None, needs=_run_time_needs, check_command=None):
    """Write the cross-check tree of ``entries`` under ``out`` as ``tool`` ``version`` exports it;
    return the model folders (``needs``, ``check_command``: as for :func:`readme_text`)."""
    platform = platform or current_platform()
    if platform not in PLATFORMS:
        raise CrossCheckError(f"platform {platform!r} is not one of {', '.join(PLATFORMS)}")
    for label, value in (("tool", tool), ("version", version)):
        if not value or "/" in value or "\\" in value or value in (".", ".."):
            raise CrossCheckError(f"{label} {value!r} cannot be a folder name")
    seen = {}
    for entry in entries:
        if entry.model in seen:
            raise CrossCheckError(f"two FMUs are named {entry.model}: {seen[entry.model]} and {entry.fmu}"
                                  " (give only one)")
        seen[entry.model] = entry.fmu
    folders = []
    for entry in entries:
        folder = model_folder(out, entry.model, tool, version, platform)
        if folder.exists():
            shutil.rmtree(folder)      # no stale file (an old _cc.csv, an input file the FMU lost)
        folder.mkdir(parents=True)
        m = entry.model
        shutil.copyfile(entry.fmu, folder / f"{m}.fmu")
        if entry.inputs is not None:
            entry.inputs.write(folder / f"{m}_in.csv")
        entry.reference.write(folder / f"{m}_ref.csv")
        (folder / f"{m}_ref.opt").write_text(entry.experiment.opt_text())
        (folder / README).write_text(readme_text(entry, tool, version, platform, needs, check_command))
        script = folder / f"{m}_cc.sh"
        script.write_text("#!/bin/sh\n"
                          "# FMI Compliance Checker run of this FMU (cross-check rules 9.1.2): simulates it with the\n"
                          f"# inputs of {m}_in.csv over the experiment of {m}_ref.opt and writes every output at\n"
                          f"# every step to {m}_cc.csv ({check_command or 'a validation of the tree'} then compares it\n"
                          f"# with {m}_ref.csv). FMUCHECK: the checker's executable (default: on PATH).\n"
                          f'cd "$(dirname "$0")" && exec {fmucheck_command(entry, platform)}\n')
        script.chmod(0o755)
        folders.append(folder)
    return folders
