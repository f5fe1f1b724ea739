"""FMI cross-check trees of any FMUs, with reference results, and their validation.

What the FMI Cross-Check rules 4.1 (modelica/fmi-cross-check, FMI-CROSS-CHECK-RULES.md,
sections 9.1.4, 9.1.5 and appendix B; the README of that repository) ask of an exporting
tool, per FMU::

    fmus/2.0/cs/<platform>/<tool>/<version>/<Model>/
        <Model>.fmu
        <Model>_ref.csv    reference result: "time" first, then at most 9 variables (10 columns)
        <Model>_in.csv     input signals, if the FMU has inputs (all of them)
        <Model>_ref.opt    StartTime, StopTime, StepSize, RelTol
        ReadMe.txt         what the FMU is and how the files were made
        <Model>_cc.sh      the FMI Compliance Checker command (rule 9.1.2) for this folder

CSV files: comma separated, the header line names quoted with ``"`` exactly as in the
model description, numbers unquoted as C floating-point literals, no comments, at most
1 MB (an FMU at most 10 MB: fmpy's ``validate_vendor_repo``).

**Inputs are sampled at the communication points.**  FMI 2.0 co-simulation inputs
are set by the importer before each ``fmi2DoStep(t_k, h)``; these FMUs hold each input
over ``[t_k, t_k + h]``.  The rules say only that "if intermediate values are required
for continuous signals, linear interpolation is to be applied", and importers differ
between rows: fmpy's ``simulate_fmu`` interpolates linearly at ``t_k`` (and at a
duplicated time takes the later row), the FMI Compliance Checker interpolates linearly
too (and at a duplicated time takes the earlier row).  So ``<Model>_in.csv`` here has
exactly one row per communication point ``t_k = StartTime + k StepSize`` and no
duplicated time: at ``t_k`` every importer, interpolating or holding, sets the row's
value exactly.  The step is ``2^-10 s`` (about 1 ms), a short binary fraction: ``k h``
is exact in floating point, so an importer that adds ``h`` k times (the Compliance
Checker does: ``tcur = tcur + h``) lands on the rows as exactly as one that
multiplies (fmpy).  With ``h = 0.001`` the accumulated time drifts by ~1e-13 s from
the rows and the interpolation mixes neighbouring rows by a weight of ~1e-10: enough
to flip the ``sign(S)`` of a sliding-mode law.

**Reference results are runs of cosim.**  A component of a closed loop (the
loop co-simulated by cosim's master, say) gets as ``_in.csv`` the
values its inputs had in the loop at each ``t_k`` (what the master set before the
component's ``fmi2DoStep(t_k, h)``: with Gauss-Seidel, the outputs at ``t_{k+1}`` of
the components stepped before it, at ``t_k`` of the others); its ``_ref.csv`` is the
run of the FMU *alone* on that table (an FMI loop of its own), which is also checked
against the loop's recording.  An FMU given without a loop gets its inputs held at
their start values.

:func:`validate_tree` checks a tree: fmpy's own checks of ``validate_vendor_repo``,
the stricter model-description checks of the cross-check repository's CI, the rules
above, the input-file conventions of the FMI Compliance Checker (``fmuCheck``'s
``fmi2_read_input_file``), and a replay of every FMU with ``fmpy.simulate_fmu`` on its
``_in.csv`` against its ``_ref.csv`` (and of a ``<Model>_cc.csv`` written by
``fmuCheck``, if there is one).
"""
from cosim.cross_check.tables import CrossCheckError, Experiment, FMI_TYPE, FMI_VERSION, MAX_CSV_BYTES, MAX_FMU_BYTES, MAX_REFERENCE_VARIABLES, NOT_COMPLIANT, PLATFORMS, README, README_NAMES, REL_TOL, START_TIME, STEP_SIZE, STOP_TIME, TOLERANCE, Table, TableError, read_table  # noqa: F401
from cosim.cross_check.replay import Entry, default_experiment, held_inputs, input_variables, loop_entries, model_identifier, reference_outputs, replay, standalone_entry  # noqa: F401
from cosim.cross_check.tree import current_platform, fmucheck_command, model_folder, readme_text, write_tree  # noqa: F401
from cosim.cross_check.validate import FolderReport, find_model_folders, fmucheck_input_problems, read_fmucheck_output, validate_folder, validate_tree  # noqa: F401
