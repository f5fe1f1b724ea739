"""The ``ansftsmc`` command line (also ``python -m ansftsmc``)."""
import argparse
import itertools
import os
import re
import signal
import sys
from pathlib import Path

EXAMPLES = {
    "run": """examples:
  ansftsmc run paper                                   # the paper's Section 4, law (22)
  ansftsmc run paper --set controller.switching=tanh   # the chattering-free law (39)
  ansftsmc run paper --set controller.k1=3 --set plant.m2=1.8 --out out/heavy
  ansftsmc run paper --step-size 0.0005 --master jacobi --no-plots
  ansftsmc run paper --native                          # the native C FMUs (build/native/), same results
  ansftsmc run --controller NSFTSMC --set controller.delta=0
  ansftsmc run my_scenario.toml --out out/mine""",
    "export-ssp": """examples:
  ansftsmc export-ssp -o loop.ssp                   # the paper's loop, for OMSimulator, libcosim, Ecos, fmpy.ssp
  ansftsmc export-ssp --set controller.switching=tanh --set plant.m2=1.8 -o heavy.ssp
  ansftsmc export-ssp my.toml --controller NSFTSMC -o mine.ssp""",
    "build": """examples:
  ansftsmc build              # build what is missing or stale into build/fmus/
  ansftsmc build --force
  ansftsmc build --native     # native C FMUs, no Python inside, into build/native/ (README: which to take)
  ansftsmc build --urdf my_arm.urdf            # my_arm_Arm.fmu, my_arm_ANSFTSMC.fmu, ... (name from the URDF)
  ansftsmc build --urdf ur5.urdf --name UR5    # UR5_Arm.fmu, UR5_ANSFTSMC.fmu, UR5_NSTSMC.fmu, ...
  ansftsmc build --urdf true.urdf --nominal-urdf identified.urdf   # controllers believe identified.urdf""",
    "compare": """examples:
  ansftsmc compare                 # all controllers, out/compare/metrics.md and Figs. 9-18
  ansftsmc compare --no-plots --stop-time 5
  ansftsmc compare ur5 --stop-time 6    # the three controllers on the UR5 (per-joint errors figure)
  ansftsmc compare ur5 --stop-time 6 --tuned ansftsmc/scenarios/ur5_tuned.toml   # and the tuned gains""",
    "sweep": """examples:
  ansftsmc sweep --vary plant.m2=uniform(1.2,1.8) --vary plant.m1=normal(0.5,0.05) --samples 500 --seed 1
  ansftsmc sweep --grid controller.k1=0.5:5:10 --vary plant.m2=uniform(1.2,1.8) --samples 20
  ansftsmc sweep --vary plant.m2=uniform(1,3) --scheduler tcp://cluster:8786 --out out/m2
  ansftsmc sweep --vary plant.m2=uniform(1,3) --scheduler tcp://cluster:8786 --out out/m2 --resume

Every finished run is appended to <out>/journal.jsonl as it arrives.  A study stopped
(Ctrl-C, SIGTERM, a lost machine) is finished by the same command with --resume: only
the missing runs are run, and the tables equal those of an uninterrupted study.""",
    "validate": """examples:
  ansftsmc validate                       # the project's FMUs (built if needed)
  ansftsmc validate my/Other.fmu
  ansftsmc validate --cross-check xc      # a tree of `ansftsmc cross-check xc`: one line per FMU,
                                          # problems indented; exit 1 on any problem (for your CI)
  ansftsmc validate --cross-check xc --tolerance 1e-6 --no-simulate""",
    "cross-check": """examples:
  ansftsmc cross-check xc                 # the project's FMUs, with their committed references
  ansftsmc cross-check xc --fmu build/fmus/UR5_Arm.fmu --fmu build/fmus/UR5_ANSFTSMC.fmu
                                          # ... and more FMUs, run alone with inputs at their start values
  ansftsmc cross-check xc --scenario ur5.toml --no-project
                                          # every component of a loop, inputs recorded from the loop
  ansftsmc cross-check xc --tool my-tool --tool-version 2.1 --stop-time 2
  ansftsmc cross-check --update-references    # rewrite the references committed beside each model
then:
  python -m fmpy.cross_check.validate_vendor_repo xc     # fmpy's checker (no trailing slash!)
  ansftsmc validate --cross-check xc""",
    "tune": """examples:
  ansftsmc tune paper --gain k1 --gain lambda1 --seed 1            # two gains in their recommended ranges
  ansftsmc tune ur5 --generations 20 --settle 4 --out out/ur5_tuned
  ansftsmc tune paper --controller NSFTSMC --gain b0=0:20 --gain delta=0:0.1
  ansftsmc run out/tune_paper/best.toml                          # the best gains found

The cost of a run: the |error| integral after --settle, plus --weight times the torques' total
variation; a torque above the controller's tau_max is infeasible.  Every candidate is kept in
<out>/evaluations.jsonl; stopped, the same command with --resume runs only the others.

The default ranges are the FMU's recommended ones, made for the paper's two-link arm: on another
robot, widen them with --gain NAME=LOW:HIGH.  ansftsmc/scenarios/ur5_tuned.toml was found by
  {ur5_tuned}""",
    "info": """examples:
  ansftsmc info build/fmus/ANSFTSMC.fmu""",
}


class UserError(Exception):
    """An error in what the user asked for: reported in one line, exit code 2."""


def _parse_value(text):
    lowered = text.strip().lower()
    if lowered in ("true", "false"):
        return lowered == "true"
    try:
        return float(text)
    except ValueError:
        return text.strip()


def parse_settings(items):
    """``["controller.k1=3", ...]`` -> ``{"controller": {"k1": 3.0}}``."""
    settings = {}
    for item in items or []:
        name, equals, value = item.partition("=")
        component, dot, variable = name.strip().partition(".")
        if not equals or not dot or not component or not variable:
            raise UserError(f"--set {item!r}: expected component.variable=value, e.g. controller.k1=3")
        settings.setdefault(component, {})[variable] = _parse_value(value)
    return settings


def _controller(text):
    """``--controller``: a controller of the registry, in any case (``nsftsmc`` is NSFTSMC)."""
    from ansftsmc.models import CONTROLLERS
    for name in CONTROLLERS:
        if name.lower() == text.strip().lower():
            return name
    raise argparse.ArgumentTypeError(f"unknown controller {text!r}; the controllers are {', '.join(CONTROLLERS)}")


def _origin(scenario, settings, component, name):
    """Where ``component.name`` got its value: the --set, the scenario file's line, or the FMU's default."""
    where = scenario.origin(component, name)
    if where == "override":
        return "set by " + next((f"--set {item}" for item in settings if item.partition("=")[0].strip()
                                 == f"{component}.{name}"), "the command line")
    return f"set in {where.split(' (')[0]}" if where else "the FMU's default"


PARAMETER_MESSAGE = re.compile(r"^parameter (\S+) = ")


def _explained(exc, scenario, settings):
    """A CosimError of parameters, in the user's terms: each parameter, where it was set, its range;
    then the FMI detail."""
    problems = []
    for status, text in exc.messages:
        match = PARAMETER_MESSAGE.match(text)
        if status == "Error" and match and exc.component:
            where = _origin(scenario, settings, exc.component, match.group(1))
            problems.append(f"{exc.component}.{text[len('parameter '):].replace(' is ', f' ({where}) is ', 1)}")
    if not problems:
        return exc
    detail = str(exc).split(": ", 1)[1].split("; the FMU logged:")[0]
    return UserError(f"{'; '.join(problems)} [{detail}]")


def _with_partial_results(error, result, out):
    """``error`` with the rows recorded before the failure written to ``out/results.csv`` and said so."""
    from cosim.master import time_text
    from cosim.results import write_csv
    if result is None or not len(result):
        return error
    write_csv(out / "results.csv", result)
    rows = f"{len(result)} row{'s' if len(result) != 1 else ''}"
    return UserError(f"{error}; the {rows} up to t = {time_text(result['time'][-1])} s are in {out / 'results.csv'}")


def _show_messages(scenario, settings, log_file):
    """``on_message`` for a run: an FMU's warnings and errors on the console (stderr) and in ``log_file``."""
    def show(component, status, text):
        match = PARAMETER_MESSAGE.match(text)
        where = f" ({_origin(scenario, settings, component, match.group(1))})" if match else ""
        line = f"{status.lower()}: {component}: {text}{where}"
        if status == "Warning":   # errors: the run's error message says them
            print(line, file=sys.stderr)
        with open(log_file, "a", encoding="utf-8") as log:
            log.write(line + "\n")
    return show


class _Progress:
    """A tqdm progress bar with rate and ETA on a terminal; nothing when quiet or not a terminal."""

    def __init__(self, quiet, unit):
        self.bar = None
        self.enabled = not quiet and sys.stderr.isatty()
        self.unit = unit

    def __call__(self, done, total):
        if not self.enabled:
            return
        if self.bar is None:
            from tqdm import tqdm
            # ``initial``: work done before (a resumed study) counts in the bar, not in the rate
            self.bar = tqdm(total=total, initial=done, unit=self.unit, file=sys.stderr, dynamic_ncols=True)
        self.bar.update(done - self.bar.n)
        if done >= total:
            self.close()

    def close(self):
        if self.bar is not None:
            self.bar.close()
            self.bar = None


def _scenario_file(args):
    """The command's scenario file, read and parsed once (kept on ``args`` for every later use)."""
    if getattr(args, "scenario_file", None) is None:
        from ansftsmc.paper import read
        args.scenario_file = read(args.scenario)
    return args.scenario_file


def _scenario_name(args):
    """The scenario's name, as :class:`cosim.scenario.Scenario` has it."""
    source = _scenario_file(args)
    return str(source.data.get("name", source.path.stem))


def _scenario_components(args):
    """The scenario file's [components] (FMU file names as written), or None if not a table (loading says why)."""
    components = _scenario_file(args).data.get("components")
    return dict(components) if isinstance(components, dict) else None


def _controller_file(args):
    """--controller's FMU file: ``NSTSMC.fmu``, or ``UR5_NSTSMC.fmu`` where the scenario's controller is a
    robot's (``UR5_ANSFTSMC.fmu``)."""
    from ansftsmc.models import CONTROLLERS
    current = Path(str((_scenario_components(args) or {}).get("controller", ""))).stem
    for name in CONTROLLERS:
        if current.endswith("_" + name):
            return f"{current[:-len(name)]}{args.controller}.fmu"
    return f"{args.controller}.fmu"


def _scenario(args, overrides=None, **options):
    from ansftsmc.paper import load
    from cosim.scenario import ScenarioError
    components = {"controller": _controller_file(args)} if getattr(args, "controller", None) else None
    try:
        scenario = load(_scenario_file(args), fmu_dir=args.build_dir, overrides=overrides, components=components,
                        **options)
        if scenario.open_inputs:
            print(f"warning: {scenario.path}: {len(scenario.open_inputs)} input(s) connected to nothing stay at"
                  f" their start values: {', '.join(scenario.open_inputs)}; connect them, or list them under"
                  " unconnected = [...] if that is meant", file=sys.stderr)
        return scenario
    except ScenarioError as exc:
        if exc.key and exc.key.startswith("overrides."):      # from --set
            raise UserError(f"--set {exc.key.split('.', 1)[1]}: {exc.reason}") from None
        if exc.key and exc.key.startswith("arguments."):      # from --stop-time, --step-size, --master
            raise _option_error(exc.key.split(".", 1)[1], options, exc.reason) from None
        if exc.key == "components" and components:
            raise UserError(f"--controller needs a component named 'controller': {exc.reason}") from None
        raise


def _check_run_options(args):
    """--stop-time, --step-size and --master checked against the scenario before anything is built
    (they need no FMU); the scenario file's own errors are reported where it is loaded."""
    from cosim.scenario import ScenarioError, run_settings
    options = {name: getattr(args, name, None) for name in ("stop_time", "step_size", "master")}
    if getattr(args, "scenario", None) is None or all(value is None for value in options.values()):
        return
    try:
        run_settings(_scenario_file(args), **options)
    except ScenarioError as exc:
        if exc.key and exc.key.startswith("arguments."):
            raise _option_error(exc.key.split(".", 1)[1], options, exc.reason) from None


def _option_error(name, options, reason):
    """A run setting's error blamed on its option: ``--stop-time -1: must be > start_time = 0.0``."""
    value = options[name]
    shown = f"{value:g}" if isinstance(value, float) else str(value)
    return UserError(f"--{name.replace('_', '-')} {shown}: {reason.removeprefix(f'{name} = {value!r} ')}")


def _writable(path, option, folder=True):
    """``path``, a folder (or with ``folder=False`` a file's folder) created and writable, or a UserError
    naming ``option``: checked before any work, so that nothing is computed and then lost."""
    path = Path(path)
    directory = path if folder else path.parent
    blocking = next((p for p in (directory, *directory.parents) if p.exists() and not p.is_dir()), None)
    if blocking is not None:
        raise UserError(f"{option} {path}: {blocking} is a file, not a folder")
    if not folder and path.is_dir():
        raise UserError(f"{option} {path}: is a folder; give the name of the file to write")
    try:
        directory.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UserError(f"{option} {path}: cannot create the folder {directory}: {exc.strerror}") from None
    if not os.access(directory, os.W_OK | os.X_OK):
        raise UserError(f"{option} {path}: cannot write in the folder {directory}")
    return path


def _native_options(args):
    """``--build-dir``'s default (build/fmus, or build/native with --native, build/native-fmi3 with
    --fmi-version 3); --native excludes --lean; build's --fmi-version and --platforms go with --native,
    and each platform asked for must have its compiler here."""
    from ansftsmc.build import DEFAULT_BUILD_DIR, NATIVE_BUILD_DIR, NATIVE_FMI3_BUILD_DIR
    native = getattr(args, "native", False)
    if native and args.lean:
        raise UserError("--native and --lean exclude each other: a native FMU has no Python inside, lean or not")
    fmi_version, platforms = getattr(args, "fmi_version", None), getattr(args, "platforms", None)
    for option, value in (("--fmi-version", fmi_version), ("--platforms", platforms)):
        if value is not None and not native:
            raise UserError(f"{option} goes with --native: the Python FMUs are FMI 2.0 for Linux x86-64 only")
    if platforms is not None:
        from fmu_build import BuildError
        from fmu_build.native.platforms import resolve
        try:
            for target in resolve([name.strip() for name in platforms.split(",") if name.strip()], fmi_version or 2):
                target.compiler()
        except BuildError as exc:
            raise UserError(f"--platforms {platforms}: {exc}") from None
    if args.build_dir is None:
        args.build_dir = str(NATIVE_FMI3_BUILD_DIR if fmi_version == 3 else NATIVE_BUILD_DIR if native
                             else DEFAULT_BUILD_DIR)


def _native_build_options(args):
    """The native backend's options build's --fmi-version and --platforms ask for."""
    options = {}
    if getattr(args, "fmi_version", None) is not None:
        options["fmi_version"] = args.fmi_version
    if getattr(args, "platforms", None) is not None:
        options["platforms"] = tuple(name.strip() for name in args.platforms.split(",") if name.strip())
    return options


def _build_dir(args):
    return _writable(args.build_dir, "--build-dir")


def _first_line(error):
    return str(error).strip().splitlines()[0] if str(error).strip() else type(error).__name__


def _not_native_warning(name, error):
    """``on_error`` of a native build: one line per model that cannot be built natively."""
    print(f"warning: {name}.fmu: not built natively: {_first_line(error)}", file=sys.stderr)


def command_build(args):
    from ansftsmc.build import build_all
    from ansftsmc.robots import RobotBuildError, build_robot
    log = (lambda *_: None) if args.quiet else print
    failed = {}

    def not_native(name, error):    # --native: the others are built; each one left out says why
        failed[name] = error
        _not_native_warning(name, error)
    on_error = not_native if args.native else None
    if args.urdf:
        try:
            built = build_robot(args.urdf, _build_dir(args), name=args.name, force=args.force, log=log,
                                nominal_urdf=args.nominal_urdf, self_contained=not args.lean, native=args.native,
                                on_error=on_error, **_native_build_options(args))
        except RobotBuildError as exc:
            raise UserError(str(exc)) from None
    else:
        if args.name or args.nominal_urdf:
            raise UserError("--name and --nominal-urdf go with --urdf")
        built = build_all(_build_dir(args), force=args.force, log=log, self_contained=not args.lean,
                          native=args.native, on_error=on_error, **_native_build_options(args))
    if failed:
        rest = f"the other {len(built)} are in {args.build_dir}" if built else "none was built"
        raise UserError(f"{len(failed)} of {len(failed) + len(built)} FMUs cannot be built natively yet:"
                        f" {', '.join(f'{name}.fmu' for name in failed)} (the warnings above say why); {rest};"
                        " without --native all are built as Python FMUs")
    return 0


def _loop_files(args):
    """The FMU files of the command's loop: the scenario's [components], --controller's in place of its
    controller; None if the scenario has no such table (loading it then says why)."""
    files = _scenario_components(args)
    if files is not None and getattr(args, "controller", None):
        files["controller"] = _controller_file(args)
    return files


def _models_of(args):
    """The project's two-link models the command's scenario names (bare ``ANSFTSMC.fmu``, ...): all of
    them for ``compare`` of the paper loop; none for a robot's; all when the scenario cannot be read
    (loading it then says why)."""
    from ansftsmc.models import BY_NAME
    files = _loop_files(args)
    if files is None:
        return list(BY_NAME)
    named = [Path(f).stem for f in files.values() if isinstance(f, str) and Path(f).parent == Path(".")]
    if args.command == "compare" and any(name in BY_NAME for name in named):
        return list(BY_NAME)
    return [name for name in BY_NAME if name in named]


def _build_for(args, log, needed=()):
    """Build the two-link FMUs, and a shipped robot's when the scenario is named after it (``run ur5``).
    They run here, in this Python: where this machine cannot make self-contained FMUs (no shared
    libpython, no headers), lean ones do, with a note.

    With --native, native FMUs; one the command needs (the scenario's, with --controller's, and the
    FMU files ``needed``) that cannot be built natively is an error naming it: no Python FMU in its
    place, which would make the run something else than asked."""
    from fmu_build.python import runtime
    from ansftsmc.build import build_all
    from ansftsmc.robots import build_robot, shipped_urdf
    _check_run_options(args)
    build_dir = _build_dir(args)
    self_contained = not args.lean
    if not args.native and self_contained and runtime.available() is not None:
        log(f"note: building lean FMUs ({runtime.available()}); they run in this Python as well")
        self_contained = False
    failed = {}
    on_error = failed.__setitem__ if args.native else None
    models = _models_of(args)
    if models:
        build_all(build_dir, models=models, log=log, self_contained=self_contained, native=args.native,
                  on_error=on_error)
    for prefix in _shipped_robots_of(args):
        build_robot(shipped_urdf(prefix.lower()), build_dir, name=prefix, log=log, self_contained=self_contained,
                    native=args.native, on_error=on_error)
    _require_native(failed, [*(_loop_files(args) or {}).values(), *needed])


def _require_native(failed, files):
    """A UserError naming the FMU ``files`` among the models that ``failed`` to build natively {name: error}."""
    names = [Path(str(f)).stem for f in files if Path(str(f)).parent == Path(".")]
    missing = [name for name in failed if name in names]
    if missing:
        reasons = {}     # the FMUs that fail alike in one clause
        for name in missing:
            reasons.setdefault(_first_line(failed[name]), []).append(f"{name}.fmu")
        raise UserError("--native: " + "; ".join(f"{', '.join(fmus)} cannot be built natively yet: {reason}"
                                                 for reason, fmus in reasons.items())
                        + f"; without --native the command runs {'its' if len(missing) == 1 else 'their'} Python FMU"
                        + ("" if len(missing) == 1 else "s"))


def _shipped_robots_of(args):
    """The shipped robots (``UR5``) whose FMUs (``UR5_ANSFTSMC.fmu``) the scenario names."""
    from ansftsmc.robots import shipped_urdf
    files = list((_scenario_components(args) or {}).values())
    if getattr(args, "controller", None):
        files.append(_controller_file(args))
    prefixes = {Path(str(f)).stem.split("_")[0] for f in files if "_" in Path(str(f)).stem}
    return sorted(p for p in prefixes if p.isupper() and shipped_urdf(p.lower()) is not None)


def _folder_name(name):
    """A scenario's name as a folder name: no spaces or path separators (``heavy arm`` -> ``heavy_arm``)."""
    return re.sub(r"[^A-Za-z0-9._-]+", "_", name.strip()).strip("_") or "scenario"


def command_run(args):
    import numpy as np

    from ansftsmc.metrics import is_tracking_loop, loop_metrics, steady_name
    from cosim.master import CosimError, simulate
    from cosim.results import write_csv

    log = (lambda *_: None) if args.quiet else print
    out = _writable(args.out or Path("out") / _folder_name(_scenario_name(args)), "--out")
    _build_for(args, log)
    scenario = _scenario(args, parse_settings(args.set), stop_time=args.stop_time, step_size=args.step_size,
                         master=args.master)
    progress = _Progress(args.quiet, "step")
    (out / "run.log").write_text("")
    (out / "results.csv").unlink(missing_ok=True)     # not an earlier run's, should this one fail
    try:
        result = simulate(scenario.system, stop_time=scenario.stop_time, step_size=scenario.step_size,
                          master=scenario.master, start_time=scenario.start_time, progress=progress,
                          on_message=_show_messages(scenario, args.set or [], out / "run.log"))
    except CosimError as exc:
        raise _with_partial_results(_explained(exc, scenario, args.set or []), exc.result, out) from None
    finally:
        progress.close()
    write_csv(out / "results.csv", result)
    log(f"wrote {out / 'results.csv'} ({len(result)} rows)")
    tracking = is_tracking_loop(result)
    if not args.no_plots:
        from ansftsmc.figures import joint_figures, paper_figures, recorded_figures
        if tracking and "controller.b_hat[1]" in result.dtype.names and "plant.q[3]" not in result.dtype.names:
            from cosim.system import effective_item, model_description
            variables = {v.name: v for v in model_description(scenario.system.components["controller"]).modelVariables}
            switching = effective_item(variables, scenario.system.parameters.get("controller", {}), "switching")
            paths = paper_figures(result, out, label=f"ANSFTSMC, {switching}")
        elif tracking:
            paths = joint_figures(result, out, label=Path(scenario.system.components["controller"]).stem)
        else:
            paths = recorded_figures(result, out)
        for path in paths:
            log(f"wrote {path}")
    if tracking:   # the metrics even with -q: they are the run's result
        metrics = loop_metrics(result)
        steady = steady_name(result["time"][0], result["time"][-1])
        print(f"{'joint':>5} {steady:>15} {'t_conv(0.01) s':>15} {'max|tau|':>10} {'TV(tau)':>10}")
        for i, m in enumerate(metrics, start=1):
            late = "n/a" if np.isnan(m[steady]) else f"{m[steady]:.3e}"
            print(f"{i:>5} {late:>15} {m['t_conv(0.01)']:>15.3f} {m['max|tau|']:>10.2f} {m['TV(tau)']:>10.1f}")
        if any(np.isinf(m["t_conv(0.01)"]) for m in metrics):
            print("t_conv(0.01): inf where |e| is not below 0.01 rad at the end of the run")
    return 0


def command_export_ssp(args):
    from ansftsmc.ssp import export_ssp

    output = _writable(args.output, "-o", folder=False)
    _build_for(args, (lambda *_: None) if args.quiet else print)
    threads = None if args.libcosim_threads < 0 else args.libcosim_threads
    path = export_ssp(_scenario(args, parse_settings(args.set)), output, worker_threads=threads)
    if not args.quiet:
        print(f"wrote {path}")
    return 0


def command_compare(args):
    from ansftsmc.compare import PROPOSED, compare, write_metrics
    from ansftsmc.figures import comparison_figures, joint_comparison_figures

    log = (lambda *_: None) if args.quiet else print
    out = _writable(args.out or Path("out") / ("compare" if args.scenario == "paper" else f"compare_{args.scenario}"),
                    "--out")
    from ansftsmc.compare import CASES, controller_prefix, tuned_cases
    cases = None
    if args.tuned:
        try:
            cases = {**CASES, **tuned_cases(args.tuned, args.build_dir, _scenario_file(args))}
        except (OSError, ValueError, KeyError) as exc:
            raise UserError(f"--tuned: {exc}") from None
    prefix = controller_prefix(_scenario_file(args))
    _build_for(args, log, needed=[prefix + fmu for fmu, _ in (cases or CASES).values()])
    # loaded here for its checks (--stop-time, --step-size, the FMUs): the cases swap the controller
    source = _scenario(args, stop_time=args.stop_time, step_size=args.step_size).source
    results, rows = compare(args.build_dir, stop_time=args.stop_time, step_size=args.step_size,
                            progress=None if args.quiet else (lambda label: print(f"running {label}")),
                            scenario=source, cases=cases)
    csv_path, md_path = write_metrics(rows, out)
    log(f"wrote {csv_path} and {md_path}")
    if not args.no_plots:
        two_joints = max(row["joint"] for row in rows) == 2
        # the paper's Figs. 9-18 (two-link), and every controller's errors in one figure (any controller
        # of the registry appears there)
        paths = (comparison_figures(results, out, PROPOSED) if two_joints else []) + joint_comparison_figures(results, out)
        for path in paths:
            log(f"wrote {path}")
    if not args.quiet:
        print(md_path.read_text())
    return 0


def _study_spec(scenario, vary, grid, args):
    """What the study is, as its journal records it (with the FMUs by digest: a rebuilt FMU is another
    study): a resumed study must be this one."""
    return {"scenario": scenario.name,
            "vary": [{"name": v.name, "distribution": v.kind, "arguments": list(v.arguments)} for v in vary],
            "grid": [{"name": g.name, "values": list(g.values)} for g in grid],
            "samples": args.samples, "seed": args.seed,
            "settings": {"stop_time": scenario.stop_time, "step_size": scenario.step_size,
                         "start_time": scenario.start_time, "master": scenario.master},
            "evaluation": "ansftsmc.study.tracking_evaluation"}


def _security(args):
    """dask's TLS security from --tls-ca-file, --tls-cert, --tls-key (all three, with a tls:// scheduler), or None."""
    files = {"--tls-ca-file": args.tls_ca_file, "--tls-cert": args.tls_cert, "--tls-key": args.tls_key}
    if not any(files.values()):
        if args.scheduler and args.scheduler.startswith("tls://"):
            raise UserError(f"--scheduler {args.scheduler} is a TLS scheduler: give --tls-ca-file, --tls-cert and"
                            " --tls-key (the certificates its workers and clients use)")
        return None
    missing = [flag for flag, value in files.items() if not value]
    if missing:
        raise UserError(f"TLS needs --tls-ca-file, --tls-cert and --tls-key together; missing {', '.join(missing)}")
    for flag, value in files.items():
        if not Path(value).is_file():
            raise UserError(f"{flag} {value}: no such file")
    if not (args.scheduler or "").startswith("tls://"):
        raise UserError("--tls-ca-file, --tls-cert, --tls-key go with a TLS scheduler: --scheduler tls://host:port")
    from distributed.security import Security
    return Security(tls_ca_file=args.tls_ca_file, tls_client_cert=args.tls_cert, tls_client_key=args.tls_key,
                    require_encryption=True)


def command_sweep(args):
    from ansftsmc.study import tracking_evaluation, write_study
    from cosim.cluster import ShippingError
    from cosim.journal import JournalError
    from cosim.scenario import ScenarioError
    from cosim.sweep import Grid, Interrupted, SweepError, Vary, run_study, study_runs
    from cosim.system import SystemDescriptionError, check_parameters, describe, nest

    try:
        vary = [Vary.parse(v) for v in args.vary or []]
    except SweepError as exc:
        raise UserError(f"--vary {exc}") from None
    try:
        grid = [Grid.parse(g) for g in args.grid or []]
    except SweepError as exc:
        raise UserError(f"--grid {exc}") from None
    if not vary and not grid:
        raise UserError("nothing to vary: give --vary and/or --grid")
    if args.samples < 1:
        raise UserError(f"--samples {args.samples}: must be >= 1")
    log = (lambda *_: None) if args.quiet else print
    out = _writable(args.out, "--out")
    _build_for(args, log)
    scenario = _scenario(args, stop_time=args.stop_time, step_size=args.step_size)
    try:   # each varied name must be a settable Real (checked with a placeholder value)
        check_parameters(nest({spec.name: 1.0 for spec in [*vary, *grid]}), describe(scenario.system))
    except SystemDescriptionError as exc:
        raise ScenarioError(f"--vary/--grid: {exc}") from None
    runs = study_runs(vary, grid, args.samples, args.seed)
    where = args.scheduler or (f"{args.workers} local worker process(es)" if args.workers else "this process")
    progress = _Progress(args.quiet, "run")
    log(f"{len(runs)} runs of {scenario.name} ({scenario.stop_time:g} s, h = {scenario.step_size:g} s) on {where}")
    try:
        rows, series = run_study(scenario.system, runs, tracking_evaluation, out, _study_spec(scenario, vary, grid, args),
                                 resume=args.resume, stop_time=scenario.stop_time, step_size=scenario.step_size,
                                 start_time=scenario.start_time, master=scenario.master, workers=args.workers,
                                 scheduler=args.scheduler, progress=progress, log=log, security=_security(args))
    except ShippingError as exc:
        raise UserError(str(exc)) from None
    except JournalError as exc:
        raise UserError(f"--resume: {exc}; run without --resume to start the study afresh") from None
    except Interrupted as exc:
        progress.close()
        print(f"ansftsmc sweep: stopped by {signal.Signals(exc.signum).name}: {exc.finished} of {exc.total}"
              f" runs are in {exc.journal_path}; the same command with --resume runs the others", file=sys.stderr)
        return 128 + exc.signum
    finally:
        progress.close()
    names = [spec.name for spec in [*grid, *vary]]
    summary = write_study(rows, series, out, scenario.stop_time, names)
    failed = [r for r in rows if r["error"]]
    log(f"wrote {out / 'samples.csv'}, summary.csv and figures; {len(failed)} run(s) failed")
    if not args.quiet:
        print(f"{'metric':<20} {'p5':>10} {'p50':>10} {'p95':>10}")
        for entry in summary:
            print(f"{entry['metric']:<20} {entry['p5']:>10.3g} {entry['p50']:>10.3g} {entry['p95']:>10.3g}")
    return 0


def _gains(items):
    """``--gain k1`` (its recommended range) or ``--gain k1=0.5:3`` -> {name: None or (low, high)}."""
    gains = {}
    for item in items or []:
        name, equals, bounds = item.partition("=")
        if not equals:
            gains[name.strip()] = None
            continue
        low, colon, high = bounds.partition(":")
        try:
            gains[name.strip()] = (float(low), float(high))
        except ValueError:
            raise UserError(f"--gain {item!r}: expected NAME or NAME=LOW:HIGH, e.g. k1=0.5:3") from None
        if not colon:
            raise UserError(f"--gain {item!r}: expected NAME or NAME=LOW:HIGH, e.g. k1=0.5:3")
    return gains


def recorded_tune(path):
    """The ``ansftsmc tune ...`` command a tuned scenario file records (its ``# found by:`` comment), or None."""
    head, found, rest = Path(path).read_text().partition("# found by:")
    if not found:
        return None
    lines = rest.splitlines()
    words = " ".join([lines[0], *(line.lstrip("#") for line in
                                  itertools.takewhile(lambda line: line.startswith("#"), lines[1:]))]).split()
    command = " ".join(words)
    return re.split(r" \(\d+ runs", command)[0]


def tune_hint(scenario_name, controller_file):
    """A note for ``tune`` with its default ranges: the command of a shipped scenario tuned on the same loop
    and controller (``ur5_tuned.toml``), which widened them; None if there is none."""
    from ansftsmc.paper import SCENARIO_DIR
    from cosim.scenario import tomllib
    for path in sorted(SCENARIO_DIR.glob(f"{scenario_name}_tuned*.toml")):
        controller = tomllib.loads(path.read_text()).get("components", {}).get("controller")
        command = recorded_tune(path)
        if controller == controller_file and command:
            return (f"note: the default ranges are the FMU's recommended ones, made for the paper's two-link arm;"
                    f" {path.name} was found with wider ones: {command}")
    return None


def command_tune(args):
    from ansftsmc.tune import TuneError, cost_text, gain_space, start_cost, tune, write_results
    from cosim.system import model_description

    log = (lambda *_: None) if args.quiet else print
    _build_for(args, log)
    scenario = _scenario(args, stop_time=args.stop_time, step_size=args.step_size)
    system = scenario.system
    fmu = system.components["controller"]
    variables = {v.name: v for v in model_description(fmu).modelVariables}
    set_values = system.parameters.get("controller", {})
    ranges = {name: bounds for name, bounds in _ranges(fmu).items() if variables[name].type == "Real"
              and variables[name].causality == "parameter"}
    values = {name: float(set_values.get(name, variables[name].start)) for name in ranges}
    n = sum(1 for v in model_description(system.components["plant"]).modelVariables if v.name.startswith("q["))
    if "tau_max" in variables:
        tau_max = [float(set_values.get("tau_max", variables["tau_max"].start))] * n
    else:
        tau_max = [float(set_values.get(f"tau_max[{i}]", variables[f"tau_max[{i}]"].start)) for i in range(1, n + 1)]
    if not 0.0 <= args.settle < scenario.stop_time:
        raise UserError(f"--settle {args.settle}: must lie in [0, {scenario.stop_time:g}) (the stop time)")
    try:
        space = gain_space(ranges, values, _gains(args.gain))
    except TuneError as exc:
        raise UserError(str(exc)) from None
    out = _writable(args.out or Path("out") / f"tune_{_folder_name(scenario.name)}", "--out")
    hint = None if args.gain else tune_hint(scenario.name, Path(fmu).name)
    if hint:
        log(hint)
    log(f"tuning {', '.join(name for name, *_ in space)} of {Path(fmu).name} on {scenario.name}"
        f" ({scenario.stop_time:g} s): {args.generations} generations of {args.population * len(space)} candidates")
    progress = _Progress(args.quiet, "run")
    try:
        best, best_cost, history = tune(system, space, out, stop_time=scenario.stop_time, step_size=scenario.step_size,
                                        master=scenario.master, settle=args.settle, weight=args.weight,
                                        tau_max=tau_max, seed=args.seed, generations=args.generations,
                                        population=args.population, workers=args.workers, scheduler=args.scheduler,
                                        security=_security(args), resume=args.resume, progress=progress, log=log)
    except TuneError as exc:
        raise UserError(str(exc)) from None
    except KeyboardInterrupt:
        progress.close()
        print(f"ansftsmc tune: stopped; the candidates evaluated so far are in {out / 'evaluations.jsonl'};"
              " the same command with --resume goes on from them", file=sys.stderr)
        return 130
    finally:
        progress.close()
    path = write_results(out, scenario, best, best_cost, history, space)
    print(f"best J = {cost_text(best_cost)} (the scenario's gains: {cost_text(start_cost(history, space))}) after"
          f" {len(history)} runs:"
          f" {', '.join(f'{k} = {v:.6g}' for k, v in best.items())}")
    log(f"wrote {path}, {out / 'history.csv'} and {out / 'history.png'}; run it: ansftsmc run {path}")
    return 0


def command_cross_check(args):
    from ansftsmc.build import build_all
    from ansftsmc.cross_check import STEP_SIZE, STOP_TIME, CrossCheckError, Experiment, cross_check, update_references

    log = (lambda *_: None) if args.quiet else print
    try:
        experiment = None
        if args.stop_time is not None or args.step_size is not None:
            experiment = Experiment(0.0, STOP_TIME if args.stop_time is None else args.stop_time,
                                    STEP_SIZE if args.step_size is None else args.step_size)
        if args.update_references:
            if args.out or args.fmu or args.scenario or args.no_project:
                raise UserError("--update-references rewrites the project's committed references only:"
                                " give no OUT, --fmu, --scenario or --no-project with it")
            if args.native:
                raise UserError("--update-references writes the references from the Python FMUs, the reference"
                                " the native ones are checked against: give no --native with it")
            build_all(_build_dir(args), log=log, self_contained=not args.lean)
            for path in update_references(args.build_dir, experiment, log=log):
                log(f"wrote {path}")
            return 0
        if not args.out:
            raise UserError("give the output folder OUT (or --update-references)")
        out = _writable(args.out, "OUT")
        failed, models = {}, None
        if not args.no_project:
            def not_native(name, error):    # --native: a tree of the others; each one left out says why
                failed[name] = error
                _not_native_warning(name, error)
            models = list(build_all(_build_dir(args), log=log, self_contained=not args.lean, native=args.native,
                                    on_error=not_native if args.native else None))
        if args.scenario and args.native:     # a scenario's loop needs all of its FMUs
            for scenario in args.scenario:
                from ansftsmc.paper import read
                _require_native(failed, dict(read(scenario).data.get("components") or {}).values())
        if models == [] and not (args.fmu or args.scenario):
            raise UserError("--native: none of the project's FMUs can be built natively yet")
        cross_check(out, args.build_dir, fmus=args.fmu or (), scenarios=args.scenario or (),
                    project=bool(models), experiment=experiment, tool=args.tool,
                    version=args.tool_version, platform=args.platform, log=log, models=models)
    except CrossCheckError as exc:
        raise UserError(str(exc)) from None
    if failed:
        raise UserError(f"{len(failed)} of {len(failed) + len(models)} project FMUs cannot be built natively yet:"
                        f" {', '.join(f'{name}.fmu' for name in failed)} (the warnings above say why); the tree"
                        f" {args.out} has the other {len(models)}; without --native it has all, as Python FMUs")
    if experiment is not None and not experiment.time_grid_is_exact():
        print(f"warning: step size {experiment.step_size!r} is not exact in binary floating point: an importer"
              " that adds it step by step (fmuCheck) drifts off the rows of the _in.csv files and interpolates"
              " between them; a binary fraction such as 2^-10 = 0.0009765625 does not", file=sys.stderr)
    return 0


def _validate_cross_check(tree, tolerance, simulate):
    """Print one line per FMU folder of a cross-check tree, problems indented; return the number failed."""
    from ansftsmc.cross_check import validate_tree

    if not Path(tree).is_dir():
        raise UserError(f"{tree}: no such folder")
    reports = validate_tree(tree, tolerance=tolerance, simulate=simulate)
    if not reports:
        print(f"{tree}: no FMU folder fmus/<FMI version>/<type>/<platform>/<tool>/<version>/<model> found")
        return 1
    root = Path(tree)
    for report in reports:
        name = report.folder.relative_to(root) if report.folder.is_relative_to(root) else report.folder
        if report.ok:
            print(f"{name}: OK" + (f" ({report.summary})" if report.summary else ""))
        else:
            print(f"{name}: {len(report.problems)} problem(s)")
            for problem in report.problems:
                print(f"  - {problem}")
        for note in report.notes:
            print(f"  note: {note}")
    failed = sum(not r.ok for r in reports)
    print(f"{tree}: {len(reports)} FMU folder(s), {failed} with problems")
    return failed


def command_validate(args):
    from fmpy.validation import validate_fmu
    from ansftsmc.build import build_all

    failed = 0
    if args.cross_check:
        failed += _validate_cross_check(args.cross_check, args.tolerance, not args.no_simulate)
        if not args.fmus:
            return 1 if failed else 0
    not_built = {}

    def not_native(name, error):    # --native: the others are validated; each one left out says why
        not_built[name] = error
        _not_native_warning(name, error)
    paths = args.fmus or list(build_all(_build_dir(args), log=lambda *_: None, self_contained=not args.lean,
                                        native=args.native, on_error=not_native if args.native else None).values())
    for path in paths:
        _fmu_file(path)
        try:
            problems = validate_fmu(str(path))
        except Exception as exc:  # not an FMU at all (e.g. not a zip file)
            problems = [f"cannot be read as an FMU: {exc}"]
        print(f"{path}: {'OK' if not problems else f'{len(problems)} problem(s)'}")
        for problem in problems:
            print(f"  - {problem}")
        failed += bool(problems)
    if not_built:
        raise UserError(f"{len(not_built)} of {len(not_built) + len(paths)} project FMUs cannot be built natively yet:"
                        f" {', '.join(f'{name}.fmu' for name in not_built)} (the warnings above say why); the other"
                        f" {len(paths)} were validated, {failed} with problems")
    return 1 if failed else 0


def _ranges(fmu):
    """{variable: (valid, recommended)} from the FMU's vendor annotations (the project's FMUs have them)."""
    import zipfile
    from xml.etree import ElementTree

    from fmu_common.model_description import ANNOTATION_TOOL
    with zipfile.ZipFile(fmu) as archive:
        root = ElementTree.fromstring(archive.read("modelDescription.xml"))
    ranges = {}
    for variable in root.iter("ScalarVariable"):
        found = variable.find(f"Annotations/Tool[@name='{ANNOTATION_TOOL}']/Range")
        if found is not None:
            ranges[variable.get("name")] = (found.get("valid", ""), found.get("recommended", ""))
    return ranges


def _fmu_file(path):
    """A UserError unless ``path`` is a file that may be an FMU: missing, or an SSP archive (``export-ssp``'s)."""
    import zipfile
    if not Path(path).is_file():
        raise UserError(f"{path}: no such file")
    if zipfile.is_zipfile(path):
        with zipfile.ZipFile(path) as archive:
            names = set(archive.namelist())
        if "SystemStructure.ssd" in names and "modelDescription.xml" not in names:
            raise UserError(f"{path} is an SSP archive (a whole loop, as export-ssp writes), not an FMU: give one of"
                            " its FMUs (resources/*.fmu inside it), or run the archive with OMSimulator, libcosim or"
                            " fmpy.ssp (docs/engines.md) and its scenario with `ansftsmc run SCENARIO.toml`")


def command_info(args):
    from cosim.system import model_description
    _fmu_file(args.fmu)
    try:
        md = model_description(args.fmu)
    except Exception as exc:    # fmpy's errors of a file that is no FMU: a zip without modelDescription.xml, ...
        raise UserError(f"{args.fmu}: cannot be read as an FMU: {exc}") from None
    ranges = _ranges(args.fmu)
    print(f"{md.modelName} (FMI {md.fmiVersion}, guid {md.guid})\n{md.description or ''}\n")
    width = max(10, *(len(str(v.start)) for v in md.modelVariables if v.start is not None))
    print(f"{'name':<18} {'causality':<10} {'type':<11} {'start':>{width}} {'unit':<7} {'range':<14} {'recommended':<12}"
          " description")
    for v in md.modelVariables:
        start = "" if v.start is None else str(v.start)
        unit = v.unit or (v.declaredType.unit if v.declaredType is not None and hasattr(v.declaredType, "unit") else "") or ""
        valid, recommended = ranges.get(v.name, ("", ""))
        if not valid and (v.min is not None or v.max is not None) and v.type in ("Real", "Integer"):
            valid = f"[{v.min if v.min is not None else '-inf'}, {v.max if v.max is not None else 'inf'}]"
        if v.type == "Enumeration":
            valid = "|".join(item.name for item in v.declaredType.items)
        print(f"{v.name:<18} {v.causality:<10} {v.type:<11} {start:>{width}} {unit:<7} {valid:<14} {recommended:<12}"
              f" {v.description or ''}")
    return 0


def make_parser():
    from ansftsmc.build import DEFAULT_BUILD_DIR, NATIVE_BUILD_DIR
    from ansftsmc.models import CONTROLLERS

    parser = argparse.ArgumentParser(prog="ansftsmc", description="ANSFTSMC (Yang et al. 2022) as FMI 2.0 FMUs:"
                                     " build, co-simulate, validate.")
    parser.add_argument("--debug", action="store_true", help="show the traceback of an error")
    sub = parser.add_subparsers(dest="command", required=True)

    def add(name, help_text, function):
        epilog = EXAMPLES.get(name)
        if name == "tune":
            from ansftsmc.paper import SCENARIO_DIR
            epilog = epilog.format(ur5_tuned=recorded_tune(SCENARIO_DIR / "ur5_tuned.toml"))
        p = sub.add_parser(name, help=help_text, description=help_text, epilog=epilog,
                           formatter_class=argparse.RawDescriptionHelpFormatter)
        p.set_defaults(function=function)
        p.add_argument("--build-dir", help=f"where the FMUs are built (default: {DEFAULT_BUILD_DIR}; with --native:"
                       f" {NATIVE_BUILD_DIR})")
        p.add_argument("-q", "--quiet", action="store_true", help="print nothing but errors")
        p.add_argument("--lean", action="store_true", help="build lean FMUs: no CPython inside (0.3 MB instead"
                       " of 3 MB), so the target needs a Python with a shared libpython (default: self-contained)")
        if name != "info":
            p.add_argument("--native", action="store_true", help="build and use native C FMUs instead (no Python"
                           " inside, equal to the Python FMUs bit for bit); each FMU asked for that cannot be built"
                           " natively yet is named, and the exit status is 2")
        return p

    p = add("build", "Build the FMUs (skips up-to-date ones).", command_build)
    p.add_argument("--force", action="store_true", help="rebuild even if up to date")
    p.add_argument("--urdf", metavar="FILE", help="build the FMUs of the robot in this URDF instead (one per model: arm, trajectory, each controller)")
    p.add_argument("--name", help="with --urdf: prefix of the FMU names (default: the URDF's robot name)")
    p.add_argument("--nominal-urdf", metavar="FILE", help="with --urdf: the controllers' nominal model from this URDF"
                   " of the same robot (default: the same URDF)")
    p.add_argument("--fmi-version", type=int, choices=(2, 3), help="with --native: FMI 2.0 (default) or FMI 3.0"
                   " co-simulation FMUs (3: into build/native-fmi3 by default)")
    p.add_argument("--platforms", metavar="LIST", help="with --native: the binaries each FMU carries, comma-separated:"
                   " linux64,win64 (FMI 2.0 names) or x86_64-linux,x86_64-windows,aarch64-linux (FMI 3.0 names;"
                   " aarch64 needs --fmi-version 3); default: this machine's")
    p = add("run", "Co-simulate a scenario; write results.csv, figures and a metrics summary.", command_run)
    p.add_argument("scenario", nargs="?", default="paper",
                   help="a scenario file (.toml) or a shipped scenario name (default: paper)")
    p.add_argument("--controller", type=_controller, choices=list(CONTROLLERS), metavar="|".join(CONTROLLERS),
                   help="swap the FMU of the component 'controller'")
    p.add_argument("--set", action="append", metavar="COMPONENT.VARIABLE=VALUE",
                   help="set a parameter, e.g. controller.switching=tanh (repeatable)")
    p.add_argument("--stop-time", type=float, help="stop time in s (default: the scenario's)")
    p.add_argument("--step-size", type=float, help="communication step in s (default: the scenario's)")
    p.add_argument("--master", choices=["gauss-seidel", "jacobi"], help="co-simulation algorithm"
                   " (default: the scenario's)")
    p.add_argument("--out", help="output folder (default: out/<scenario name>)")
    p.add_argument("--no-plots", action="store_true", help="write no figures")
    p = add("export-ssp", "Write a scenario as an SSP 1.0 archive (SystemStructure.ssd, FMUs, parameter values).",
            command_export_ssp)
    p.add_argument("scenario", nargs="?", default="paper", help="scenario file or name (default: paper)")
    p.add_argument("-o", "--output", required=True, help="the .ssp file to write")
    p.add_argument("--controller", type=_controller, choices=list(CONTROLLERS), metavar="|".join(CONTROLLERS),
                   help="swap the FMU of the component 'controller'")
    p.add_argument("--set", action="append", metavar="COMPONENT.VARIABLE=VALUE", help="set a parameter (repeatable)")
    p.add_argument("--libcosim-threads", type=int, default=0, metavar="N",
                   help="worker threads libcosim should use (default 0: the calling thread, so an FMU error is"
                        " reported instead of aborting libcosim's process; -1: libcosim's default)")
    p = add("compare", "Co-simulate the paper's comparisons (Figs. 9-18); write metrics.csv, metrics.md and figures.",
            command_compare)
    p.add_argument("scenario", nargs="?", default="paper",
                   help="the loop the controllers are swapped into (default: paper; e.g. ur5)")
    p.add_argument("--stop-time", type=float, default=10.0, help="stop time in s (default: 10)")
    p.add_argument("--step-size", type=float, default=1e-3, help="communication step in s (default: 0.001)")
    p.add_argument("--out", help="output folder (default: out/compare, or out/compare_<scenario>)")
    p.add_argument("--no-plots", action="store_true", help="write no figures")
    p.add_argument("--tuned", action="append", metavar="SCENARIO.toml", help="add the controller and gains of a"
                   " scenario ansftsmc tune wrote (best.toml) as a case (repeatable)")
    p = add("sweep", "Monte Carlo study / gain sweep of a scenario, in parallel on dask.", command_sweep)
    p.add_argument("scenario", nargs="?", default="paper", help="scenario file or name (default: paper)")
    p.add_argument("--vary", action="append", metavar="C.V=DIST",
                   help="a random parameter: uniform(low,high), normal(mean,sd) or choice(a,b,...) (repeatable)")
    p.add_argument("--grid", action="append", metavar="C.V=START:STOP:COUNT", help="a swept parameter (repeatable)")
    p.add_argument("--samples", type=int, default=100, help="random draws per grid point (default: 100)")
    p.add_argument("--seed", type=int, default=0, help="seed of the draws (default: 0)")
    p.add_argument("--workers", type=int, default=2, help="local worker processes (0: serial, no dask; default: 2)")
    p.add_argument("--scheduler", help="address of an existing dask scheduler, e.g. tcp://10.0.0.5:8786, or"
                   " tls://host:8786 with the three --tls-* files")
    p.add_argument("--tls-ca-file", metavar="PEM", help="TLS: the certificate authority the scheduler's and"
                   " workers' certificates are signed by")
    p.add_argument("--tls-cert", metavar="PEM", help="TLS: this client's certificate")
    p.add_argument("--tls-key", metavar="PEM", help="TLS: this client's private key")
    p.add_argument("--controller", type=_controller, choices=list(CONTROLLERS), metavar="|".join(CONTROLLERS), help="swap the controller FMU")
    p.add_argument("--stop-time", type=float, help="stop time of each run in s (default: the scenario's)")
    p.add_argument("--step-size", type=float, help="communication step in s (default: the scenario's)")
    p.add_argument("--out", default=str(Path("out") / "sweep"), help="output folder (default: out/sweep)")
    p.add_argument("--resume", action="store_true", help="finish the study in --out: run only the runs its"
                   " journal.jsonl lacks (the study must be the same: scenario, FMUs, --vary/--grid, --samples,"
                   " --seed, run settings)")
    p = add("validate", "Validate FMUs with fmpy, or a cross-check tree; exit 1 if any has a problem.",
            command_validate)
    p.add_argument("fmus", nargs="*", help="FMU files (default: the project's FMUs, unless --cross-check is given)")
    p.add_argument("--cross-check", metavar="OUT", help="validate the cross-check tree under OUT (fmpy's checks,"
                   " the cross-check rules, fmuCheck's input-file conventions, and a replay of every FMU with"
                   " fmpy.simulate_fmu on its _in.csv against its _ref.csv, and of any <Model>_cc.csv)")
    p.add_argument("--tolerance", type=float, default=1e-9, help="replay tolerance: |y - y_ref| <= TOLERANCE"
                   " x max(1, |y_ref|) (default: 1e-9)")
    p.add_argument("--no-simulate", action="store_true", help="check the files only, do not replay the FMUs")
    p = add("tune", "Search a controller's gains (within the FMU's ranges) for the lowest tracking cost, in"
            " parallel on dask; write the best as a scenario.", command_tune)
    p.add_argument("scenario", nargs="?", default="paper", help="scenario file or name (default: paper)")
    p.add_argument("--controller", type=_controller, choices=list(CONTROLLERS), metavar="|".join(CONTROLLERS),
                   help="swap the FMU of the component 'controller'")
    p.add_argument("--gain", action="append", metavar="NAME[=LOW:HIGH]", help="a gain to search (repeatable):"
                   " in its recommended range, or in LOW:HIGH (default: every gain with a recommended range)")
    p.add_argument("--settle", type=float, default=2.0, help="the cost integrates |e| from this time on, in s"
                   " (default: 2)")
    p.add_argument("--weight", type=float, default=1e-6, help="weight of the torques' total variation in the"
                   " cost, rad s per N m (default: 1e-6)")
    p.add_argument("--generations", type=int, default=10, help="generations of differential evolution (default: 10)")
    p.add_argument("--population", type=int, default=8, help="candidates per gain and generation (default: 8)")
    p.add_argument("--seed", type=int, default=0, help="seed of the search: the same seed, the same gains")
    p.add_argument("--stop-time", type=float, help="stop time of each run in s (default: the scenario's)")
    p.add_argument("--step-size", type=float, help="communication step in s (default: the scenario's)")
    p.add_argument("--workers", type=int, default=2, help="local dask worker processes (0: in this process)")
    p.add_argument("--scheduler", help="an existing dask scheduler instead (tcp://..., or tls:// with --tls-*)")
    p.add_argument("--tls-ca-file", metavar="PEM", help="TLS: the certificate authority")
    p.add_argument("--tls-cert", metavar="PEM", help="TLS: this client's certificate")
    p.add_argument("--tls-key", metavar="PEM", help="TLS: this client's private key")
    p.add_argument("--resume", action="store_true", help="go on from <out>/evaluations.jsonl of the same search")
    p.add_argument("--out", help="output folder (default: out/tune_<scenario name>)")
    p = add("cross-check", "Write an FMI cross-check tree (fmus/2.0/cs/<platform>/<tool>/<version>/<Model>/ with"
            " the FMU, _in.csv, _ref.csv, _ref.opt, ReadMe.txt, _cc.sh) for the project's FMUs and others.",
            command_cross_check)
    p.add_argument("out", nargs="?", help="the folder to write (it gets a fmus/ folder)")
    p.add_argument("--fmu", action="append", metavar="PATH", help="add an FMU, run alone with its inputs held at"
                   " their start values (repeatable)")
    p.add_argument("--scenario", action="append", metavar="FILE", help="add every component of a scenario"
                   " (TOML, as for `ansftsmc run`), inputs recorded from its loop (repeatable)")
    p.add_argument("--no-project", action="store_true", help="leave out the project's own FMUs")
    p.add_argument("--tool", default="ansftsmc-fmu", help="the <tool> folder name (default: ansftsmc-fmu)")
    p.add_argument("--tool-version", help="the <version> folder name (default: the project's version)")
    p.add_argument("--platform", help="the <platform> folder name (default: this machine's, e.g. linux64)")
    p.add_argument("--stop-time", type=float, help="stop time in s (default: 1.5; the committed references are"
                   " used only for the default experiment)")
    p.add_argument("--step-size", type=float, help="communication step in s (default: 2^-10 = 0.0009765625)")
    p.add_argument("--update-references", action="store_true", help="rewrite the references committed beside"
                   " each model's sources (fmu_plant/two_link_arm/TwoLinkArm_ref.csv, ...) from the current FMUs")
    p = add("info", "List the variables of an FMU with units and defaults.", command_info)
    p.add_argument("fmu", help="FMU file")
    return parser


def _one_line(text):
    """``text`` on one line (an FMU's message may hold line breaks)."""
    return " ".join(str(text).split())


def _show_warning(message, category, filename, lineno, file=None, line=None):
    """Python warnings (a URDF's, a library's) as one line on stderr, as the FMUs' warnings are."""
    print(f"warning: {_one_line(message)}", file=sys.stderr)


def main(argv=None):
    import warnings

    from ansftsmc.build import BuildError
    from cosim.master import CosimError
    from cosim.scenario import ScenarioError
    from cosim.system import SystemDescriptionError

    args = make_parser().parse_args(argv)
    try:
        _native_options(args)
        with warnings.catch_warnings():
            warnings.showwarning = _show_warning
            return args.function(args)
    except BrokenPipeError:   # the output piped into a program that stopped reading (head)
        sys.stderr.close()
        return 0
    except (UserError, BuildError, CosimError, SystemDescriptionError, ScenarioError, OSError) as exc:
        if args.debug or (isinstance(exc, OSError) and exc.filename is None):
            raise
        text = f"{exc.filename}: {exc.strerror}" if isinstance(exc, OSError) else exc
        print(f"ansftsmc {args.command}: error: {_one_line(text)}", file=sys.stderr)
        return 2
