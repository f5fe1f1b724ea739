"""The tables the documents show, computed by the code that gives them.

Each table sits in its document between ``<!-- generated: NAME -->`` and ``<!-- end: NAME -->``;
``python tools/update_docs.py`` writes them, ``tests/test_docs.py`` fails when a document's
table and the code's differ.
"""
import math
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
BLOCK = re.compile(r"(<!-- generated: (?P<name>[a-z0-9 -]+?) -->\n)(?P<body>.*?)(<!-- end: (?P=name) -->)", re.DOTALL)


def comparison_table(fmu_dir):
    """``ansftsmc compare``'s metrics table (the paper loop, 10 s, every controller)."""
    from ansftsmc.compare import compare, metrics_markdown
    return metrics_markdown(compare(fmu_dir)[1])


def _paper_runs(fmu_dir):
    from ansftsmc.metrics import loop_metrics
    from ansftsmc.paper import load
    from cosim import simulate
    for switching, label in (("sign", "`sign`, law (22)"), ("tanh", "`tanh`, law (39)")):
        scenario = load("paper", fmu_dir=fmu_dir, overrides={"controller": {"switching": switching}})
        result = simulate(scenario.system, stop_time=scenario.stop_time, step_size=scenario.step_size,
                          master=scenario.master)
        yield label, loop_metrics(result)


def paper_results(fmu_dir):
    """What ``ansftsmc run paper`` prints, for laws (22) and (39): the README's results table."""
    lines = ["| switching | joint | max \\|e\\| over [5, 10] s | time after which \\|e\\| < 0.01 rad | max \\|τ\\|"
             " | total variation of τ |", "|---|---|---|---|---|---|"]
    for label, metrics in _paper_runs(fmu_dir):
        for joint, m in enumerate(metrics, start=1):
            converged = "never" if math.isinf(m["t_conv(0.01)"]) else f"{m['t_conv(0.01)']:.2f} s"
            lines.append(f"| {label} | {joint} | {m['max|e|(t>=5)']:.1e} rad | {converged} | {m['max|tau|']:.1f} N.m"
                         f" | {m['TV(tau)']:.3g} N.m |")
    return "\n".join(lines) + "\n"


def ur5_tracking(fmu_dir):
    """ANSFTSMC on the UR5 (``ansftsmc run ur5`` and ``ur5_tuned``, 6 s): each joint's largest error during
    the move and from 1 s after it (t >= 4 s), with the paper's gains and with the tuned ones."""
    from ansftsmc.metrics import joint_errors, max_abs
    from ansftsmc.paper import load
    from cosim import simulate
    results = []
    for name in ("ur5", "ur5_tuned"):
        scenario = load(name, fmu_dir=fmu_dir)
        results.append(simulate(scenario.system, stop_time=scenario.stop_time, step_size=scenario.step_size,
                                master=scenario.master))
    paper, tuned = results
    t = paper["time"]
    lines = ["| joint | max \\|e\\| during the move (t ≤ 3 s), paper's gains | max \\|e\\| for t ≥ 4 s, paper's gains"
             " | max \\|e\\| for t ≥ 4 s, tuned (`ur5_tuned`) |", "|---|---|---|---|"]
    for i in range(1, 7):
        e, f = joint_errors(paper, i), joint_errors(tuned, i)
        lines.append(f"| {i} | {max_abs(t, e, 0.0, 3.0):.2g} rad | {max_abs(t, e, 4.0):.2g} rad |"
                     f" {max_abs(tuned['time'], f, 4.0):.2g} rad |")
    return "\n".join(lines) + "\n"


def engine_timings(fmu_dir):
    """``bench/RESULTS_engines.md`` as ``bench/bench_engines.py`` last wrote it (timings are measured in
    bench/, never in the tests: the document must show the file, not other numbers)."""
    text = (ROOT / "bench" / "RESULTS_engines.md").read_text()
    return "#### " + text[2:] if text.startswith("# ") else text      # its title, a heading of the page


#: name: (document, function of the FMU folder that gives the table)
TABLES = {
    "comparisons": ("docs/comparisons.md", comparison_table),
    "paper results": ("README.md", paper_results),
    "ur5 tracking": ("docs/robots.md", ur5_tracking),
    "engine timings": ("docs/engines.md", engine_timings),
}


def documented(path):
    """{name: table text} of the generated tables in the document ``path``."""
    return {m.group("name"): m.group("body") for m in BLOCK.finditer(Path(path).read_text())}


def write(path, tables):
    """Replace the generated tables of ``path`` by ``tables`` ({name: text})."""
    path = Path(path)
    text = BLOCK.sub(lambda m: m.group(1) + tables.get(m.group("name"), m.group("body")) + m.group(4),
                     path.read_text())
    path.write_text(text)
