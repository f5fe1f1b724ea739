"""FMI cross-check trees of any FMUs, with reference results, and their validation.

A tree is what the FMI Cross-Check rules ask of an exporting tool: per FMU a folder
``fmus/2.0/cs/<platform>/<tool>/<version>/<Model>/`` with the FMU, its inputs sampled at the
communication points, its reference (the FMU run alone on them), ``_ref.opt``, ``ReadMe.txt``
and a Compliance Checker command.  See docs/ci-kit.md.
"""
from cosim.cross_check.tables import CrossCheckError, Experiment, FMI_TYPE, FMI_VERSION, MAX_CSV_BYTES, MAX_FMU_BYTES, MAX_REFERENCE_VARIABLES, NOT_COMPLIANT, PLATFORMS, README, README_NAMES, REL_TOL, START_TIME, STEP_SIZE, STOP_TIME, TOLERANCE, Table, TableError, read_table  # noqa: F401
from cosim.cross_check.replay import Entry, default_experiment, held_inputs, input_variables, loop_entries, model_identifier, reference_outputs, replay, standalone_entry  # noqa: F401
from cosim.cross_check.tree import current_platform, fmucheck_command, model_folder, readme_text, write_tree  # noqa: F401
from cosim.cross_check.validate import FolderReport, find_model_folders, fmucheck_input_problems, read_fmucheck_output, validate_folder, validate_tree  # noqa: F401
