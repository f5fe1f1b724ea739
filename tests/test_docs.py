"""What the documents say is what the code gives.

* The generated tables (``ansftsmc/documented.py``, written by ``python tools/update_docs.py``) equal the
  code's at their printed precision (slow: they are recomputed).
* Every number the prose states is tied here to the code or to a generated table (:data:`CLAIMS`): the
  claim's text must appear in its page as written, and its number must agree with what it is tied to,
  within the tolerance the claim's wording implies ("≈ 1.5 s": to the printed digit, "of order 1e5":
  the power of ten, "below 1e-4": a bound). Changing the number in the page or in the code fails here.
* Every scenario example (```toml) loads and runs as written (slow).
* The pages are written for their readers: no H1 repeated by the H2 under it, no issue numbers,
  every page in the README's index, every relative link and anchor resolves, bench figures only in
  ``bench/`` (the pages link to them).

To tie a new number: add a claim to :data:`CLAIMS` with the phrase as the page states it and a check.
"""
import ast
import math
import re
import shutil
import tomllib
from pathlib import Path

import pytest

from ansftsmc.documented import ROOT, TABLES, documented

DOCUMENTS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
# NSFTSMC with delta = 0 switches its torque's sign at every sample: a difference in the last bit of
# any arithmetic (another CPU, libm or CPython) changes its sequence, so its row is chaotic
CHAOTIC = "NSFTSMC delta=0"


# ---- the generated tables ------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def fmus(fmu_dir, tmp_path_factory):
    from ansftsmc.robots import build_robot, shipped_urdf
    folder = tmp_path_factory.mktemp("docs_fmus")
    for fmu in Path(fmu_dir).glob("*.fmu"):
        shutil.copy(fmu, folder)
    build_robot(shipped_urdf("ur5"), folder, name="UR5", log=lambda *_: None)
    return folder


def numbers(line):
    return [float(x) for x in re.findall(r"(?<![\w.])[-+]?\d+(?:\.\d+)?(?:e[-+]?\d+)?(?![\w.])", line)]


@pytest.mark.slow      # the documents' tables recomputed (the UR5 built)
@pytest.mark.parametrize("name", sorted(TABLES))
def test_each_generated_table_is_what_the_code_gives(fmus, name):
    document, table = TABLES[name]
    shown = documented(ROOT / document)
    assert name in shown, f"{document} has no generated table {name!r} (markers <!-- generated: {name} -->)"
    expected = table(fmus)
    shown_lines, expected_lines = shown[name].splitlines(), expected.splitlines()
    assert len(shown_lines) == len(expected_lines), f"{document}: run python tools/update_docs.py"
    for got, want in zip(shown_lines, expected_lines):
        if CHAOTIC in want:   # same row, each number within a factor of two
            assert got.split("|")[1] == want.split("|")[1]
            for a, b in zip(numbers(got.split("|", 3)[3]), numbers(want.split("|", 3)[3])):
                assert (a == b == 0) or 0.5 <= a / b <= 2.0, (got, want)
        else:
            assert got == want, f"{document}, table {name!r} differs from the code; run python tools/update_docs.py"


def test_every_generated_block_is_a_table_of_the_code():
    for path in DOCUMENTS:
        for name in documented(path):
            assert name in TABLES and TABLES[name][0] == str(path.relative_to(ROOT)), (path.name, name)



def test_a_table_is_written_between_its_markers_only(tmp_path):
    # tools/update_docs.py writes through write(): a table written outside its markers, into another
    # table's block, or dropped would corrupt the page the next update reads back
    from ansftsmc.documented import write
    page = tmp_path / "page.md"
    prose = "# Title\n\nText before.\n\n"
    page.write_text(f"{prose}<!-- generated: one -->\nold 1\n<!-- end: one -->\nbetween\n"
                    "<!-- generated: two -->\nold 2\n<!-- end: two -->\nafter\n")
    write(page, {"one": "| new | 1 |\n", "three": "unused\n"})
    assert page.read_text() == (f"{prose}<!-- generated: one -->\n| new | 1 |\n<!-- end: one -->\nbetween\n"
                                "<!-- generated: two -->\nold 2\n<!-- end: two -->\nafter\n")
    assert documented(page) == {"one": "| new | 1 |\n", "two": "old 2\n"}

# ---- the numbers in the prose ---------------------------------------------------------------------------

def table(document, name):
    """The generated table ``name`` of ``document`` as a list of {header: cell}."""
    lines = [line for line in documented(ROOT / document)[name].splitlines() if line.startswith("|")]

    def cells(line):
        return [c.strip() for c in re.split(r"(?<!\\)\|", line)[1:-1]]
    header = cells(lines[0])
    return [dict(zip(header, cells(line))) for line in lines[2:]]


def column(document, name, header, where=lambda row: True):
    """The numbers of one column of a generated table (a cell such as ``1.7e-05 rad`` gives 1.7e-05;
    ``never`` gives inf), in the rows ``where`` selects."""
    values = []
    for row in table(document, name):
        if where(row):
            cell = row[header]
            values += [math.inf] if cell in ("never", "inf") else numbers(cell)
    assert values, (document, name, header)
    return values


def law(label):
    return lambda row: row["switching"].startswith(label)


def order(x):
    """The power of ten nearest to x on a log scale ("of order 1e5")."""
    return 10.0 ** round(math.log10(abs(x)))


def decade(x):
    """The power of ten at or below x ("of order 1e-2 rad" for 1.5e-2 and 2.4e-2)."""
    return 10.0 ** math.floor(math.log10(abs(x)))


def paper_scenario():
    return tomllib.loads((ROOT / "ansftsmc" / "scenarios" / "paper.toml").read_text())


def gains():
    from fmu_controller.ansftsmc.law import Gains
    return Gains()


PAPER = ("README.md", "paper results")
ADAPTATION = ("README.md", "paper adaptation")

#: (page, the text as the page states it, check: a function that is true when the number holds)
CLAIMS = [
    # README: the scenario and the paper's claims, against the paper scenario and the generated tables
    ("README.md", "(10 s at a 1 ms communication step)",
     lambda: paper_scenario()["stop_time"] == 10.0 and paper_scenario()["step_size"] == 0.001),
    ("README.md", "0.01 rad from t ≈ 1.5 s",
     lambda: round(max(column(*PAPER, "time after which \\|e\\| < 0.01 rad", law("`sign`"))), 1) == 1.5),
    ("README.md", "the error over [5, 10] s is below 1e-4 rad",
     lambda: max(column(*PAPER, "max \\|e\\| over [5, 10] s", law("`sign`"))) < 1e-4),
    ("README.md", "a total\n  variation of order 1e5 N.m",
     lambda: {order(x) for x in column(*PAPER, "total variation of τ", law("`sign`"))} == {1e5}),
    ("README.md", "(`tanh`, ε = 1)", lambda: documented_default("ANSFTSMC", "epsilon") == 1.0),
    ("README.md", "a steady error of\n  order 1e-2 rad",
     lambda: {decade(x) for x in column(*PAPER, "max \\|e\\| over [5, 10] s", law("`tanh`"))} == {1e-2}),
    ("README.md", "moves by less than 0.1 % over the last second",
     lambda: max(column(*ADAPTATION, "change over [9, 10] s, relative to the value at 10 s", law("`sign`"))) < 1e-3),
    ("README.md", "time constant 1/(ηm) = 10⁴ s at the paper's gains",
     lambda: math.isclose(1.0 / (gains().eta * gains().m), 1e4)),
    ("README.md", "(by more than 0.5 % in the last\n  second)",
     lambda: min(column(*ADAPTATION, "change over [9, 10] s, relative to the value at 10 s",
                        law("`tanh`"))[:2]) > 5e-3),
]

CLAIMS += [
    # docs/fmus.md: the shim's gate, against its C defines; the disturbance's frequency, against its description
    ("docs/fmus.md", "spins for up to 50 µs", lambda: c_define("gate.c", "SHIM_SPIN_US") == 50),
    ("docs/fmus.md", "for more than 10 ms", lambda: c_define("gate.c", "SHIM_GATE_WAIT_US") == 10_000),
    ("docs/fmus.md", "with its 100 Hz component",
     lambda: "sin(200 pi t)" in documented(ROOT / "docs" / "fmus.md")["variables twolinkarm"]),
    # docs/engines.md: the measured agreement is bench/RESULTS_engines.md's; the required one the tests'
    ("docs/engines.md", '= `master="jacobi"`; largest difference measured 2.0e-15 rad',
     lambda: bench_engines("libcosim, SSP, no worker threads") == "2.0e-15"),
    ("docs/engines.md", '= `master="jacobi"`; largest difference measured 1.7e-14 rad',
     lambda: bench_engines("Ecos, SSP") == "1.7e-14"),
    ("docs/engines.md", '= `master="jacobi"`; largest difference measured 0.0e+00 rad',
     lambda: bench_engines("container FMI 2.0, in our master") == "0.0e+00"),
    ("docs/engines.md", "the tests require agreement to 1e-9 rad",
     lambda: all("atol=1e-9" in (ROOT / "tests" / f).read_text()
                 for f in ("test_engines.py", "test_containers.py", "test_scenarios_ssp.py"))),
    ("docs/engines.md", "differs from them by up to an amount of order 1e-3 rad",
     lambda: order(float(bench_engines("ours, Gauss-Seidel (default)"))) == 1e-3),
    ("docs/engines.md", "the loop is slower with worker threads\nthan in the calling thread",
     lambda: bench_wall("libcosim, SSP, default worker threads") > bench_wall("libcosim, SSP, no worker threads")),
    # docs/robots.md: the UR5 scenario and the generated comparison
    ("docs/robots.md", "80 % of the\ntrue masses (`mass_scale = 0.8`)",
     lambda: ur5_scenario()["parameters"]["controller"]["mass_scale"] == 0.8),
    ("docs/robots.md", "the default is −9.81 m/s² along z",
     lambda: __import__("fmu_plant.robot_arm.model", fromlist=["x"]).DEFAULT_GRAVITY == (0.0, 0.0, -9.81)),
    ("docs/robots.md", "diverge with the paper's bounds** within milliseconds",
     lambda: all(float(t) < 0.1 for t in re.findall(r"diverged at t = ([0-9.]+) s",
                                                    documented(ROOT / "docs" / "robots.md")["ur5 comparison"]))),
    ("docs/robots.md", "tuned ANSFTSMC keeps every joint within 1e-3 rad from 1 s after the move",
     lambda: max(ur5_row("ANSFTSMC tuned")) < 1e-3 and ur5_move_end() + 1.0 == 4.5),
    ("docs/robots.md", "tracks within 1e-2 rad, with its\nshoulder torque at the limit",
     lambda: max(ur5_row("NSFTSMC tuned")) < 1e-2
     and table("docs/robots.md", "ur5 comparison")[5]["max \\|τᵢ\\| / τ_max,ᵢ"] == "1.00"),
    ("docs/robots.md", "errors of\nradians", lambda: max(ur5_row("NSTSMC tuned")) > 1.0),
    ("docs/robots.md", "unstable at a 1 ms\nsample", lambda: ur5_scenario()["step_size"] == 0.001),
    # docs/reliability.md: the sub-step limit, and the bound of the instantiate/free cycles' test
    ("docs/reliability.md", "more than 100,000 RK4 sub-steps",
     lambda: __import__("fmu_plant.substeps", fromlist=["x"]).MAX_SUBSTEPS == 100_000),
    ("docs/reliability.md", "10,000 instantiate/free cycles of each FMU in one process grow resident\n  memory by less than 2 MB",
     lambda: "range(10000)" in (src := (ROOT / "tests" / "test_hardening.py").read_text()) and "growth < 2.0" in src),
    # docs/mathematics.md: the paper's values, against the FMUs' defaults (the generated tables of docs/fmus.md)
    ("docs/mathematics.md", "Table 1: l1 = 1 m, l2 = 0.8 m, J1 = J2 = 5 kg m², g = 9.8 m/s²; true masses m1 = 0.5 kg,\n"
     "m2 = 1.5 kg; the controllers' nominal model `M0, C0, G0` is the same with 0.4 and 1.2 kg.",
     lambda: defaults("TwoLinkArm", l1=1, l2=0.8, J1=5, J2=5, g=9.8, m1=0.5, m2=1.5)
     and all(defaults(c, l1=1, l2=0.8, J1=5, J2=5, g=9.8, m1=0.4, m2=1.2) for c in CONTROLLERS)),
    ("docs/mathematics.md", "`d2 = cos 2t + 0.5 sin 200πt` (N m) has a 100 Hz",
     lambda: "d2 = cos 2t + 0.5 sin(200 pi t)" in documented(ROOT / "docs" / "fmus.md")["variables twolinkarm"]),
    ("docs/mathematics.md", "k1 = 2.5, k2 = 2, a = 5/3, λ1 = λ2 = 1, γ = 3/5, η = 0.1,\n  m = 0.001.",
     lambda: gains() == type(gains())(2.5, 2.0, 5 / 3, 1.0, 1.0, 3 / 5, 0.1, 0.001)
     and defaults("ANSFTSMC", k1=2.5, k2=2, a=5 / 3, lambda1=1, lambda2=1, gamma=0.6, eta=0.1, m=0.001)),
    ("docs/mathematics.md", "0.5 ≤ k1, k2, λ1, λ2 ≤ 5, 1.1 ≤ a ≤ 2,\n  0.1 ≤ γ ≤ 0.9, 0.02 ≤ η ≤ 0.2, 5e-5 ≤ m ≤ 0.1",
     lambda: recommended("ANSFTSMC") == {"k1": "[0.5, 5.0]", "k2": "[0.5, 5.0]", "lambda1": "[0.5, 5.0]",
                                         "lambda2": "[0.5, 5.0]", "a": "[1.1, 2.0]", "gamma": "[0.1, 0.9]",
                                         "eta": "[0.02, 0.2]", "m": "[5e-05, 0.1]"}),
    ("docs/mathematics.md", "the default is 0.1 for each of the three",
     lambda: defaults("ANSFTSMC", **{f"b_hat_start[{i}]": 0.1 for i in (1, 2, 3)})),
    ("docs/mathematics.md", "C1 = diag(2.5, 2.5), μ1 = 3, μ2 = 5",
     lambda: defaults("NSTSMC", **{"C1[1]": 2.5, "C1[2]": 2.5, "mu1": 3, "mu2": 5})),
    ("docs/mathematics.md", "(b0 = 2, b1 = 0.5, b2 = 0.3)",
     lambda: all(defaults(c, b0=2, b1=0.5, b2=0.3) for c in ("NSTSMC", "NSFTSMC"))),
    ("docs/mathematics.md", "(Γ1 = diag(2, 2), Γ2 = diag(5/3, 5/3))",
     lambda: defaults("NSFTSMC", **{"Gamma1[1]": 2, "Gamma1[2]": 2, "Gamma2[1]": 5 / 3, "Gamma2[2]": 5 / 3})),
    ("docs/mathematics.md", "z1 = 1, z2 = 2, δ = 0.01", lambda: defaults("NSFTSMC", z1=1, z2=2, delta=0.01)),
    ("docs/mathematics.md", "(defaults 100 and 20: both poles at −10 rad/s",
     lambda: defaults("CTC", **{"Kp[1]": 100, "Kp[2]": 100, "Kd[1]": 20, "Kd[2]": 20})
     and math.isclose(20 / 2, math.sqrt(100))),         # s^2 + Kd s + Kp = (s + 10)^2
    ("docs/mathematics.md", "which does not track (an error of 4 rad)",
     lambda: round(compared("NSTSMC (as printed)", 1, "max\\|e\\|(t>=5)")) == 4),
    ("docs/mathematics.md", "(0.5 ms by\n  default)", lambda: defaults("TwoLinkArm", max_internal_step=0.0005)),
    # docs/comparisons.md: against its generated table
    ("docs/comparisons.md", "(error of 4 rad on joint 1 at 10 s)",
     lambda: round(compared("NSTSMC (as printed)", 1, "max\\|e\\|(t>=5)")) == 4),
    ("docs/comparisons.md", "`Kp[i]` = 100, `Kd[i]` = 20: both\n  poles at −10 rad/s",
     lambda: defaults("CTC", **{"Kp[1]": 100, "Kp[2]": 100, "Kd[1]": 20, "Kd[2]": 20})),
    ("docs/comparisons.md", "keeps a steady error of a few 1e-3 rad",
     lambda: {decade(compared("CTC", j, "max\\|e\\|(t>=5)")) for j in (1, 2)} == {1e-3}),
    ("docs/comparisons.md", "20 % mass error of the nominal model",
     lambda: defaults("ANSFTSMC", m1=0.8 * 0.5, m2=0.8 * 1.5) and defaults("TwoLinkArm", m1=0.5, m2=1.5)),
    ("docs/comparisons.md", "asks for several times ANSFTSMC's peak torque",
     lambda: all(2 <= compared("CTC", j, "max\\|tau\\|") / compared("ANSFTSMC (22)", j, "max\\|tau\\|") < 10
                 for j in (1, 2))),
    ("docs/comparisons.md", "about\n  100× more precise after 5 s",
     lambda: all(order(compared("NSFTSMC delta=0.01", j, "max\\|e\\|(t>=5)")
                       / compared("ANSFTSMC (22)", j, "max\\|e\\|(t>=5)")) == 100 for j in (1, 2))),
    ("docs/comparisons.md", "about a thousand times smaller than (22)'s",
     lambda: all(order(compared("ANSFTSMC (22)", j, "TV(tau)") / compared("ANSFTSMC (39)", j, "TV(tau)")) == 1000
                 for j in (1, 2))),
    ("docs/comparisons.md", "error of a few 1e-3 rad, a total variation like (39)'s",
     lambda: {decade(compared("ANSFTSMC tanh, eps=0.01", j, "max\\|e\\|(t>=5)")) for j in (1, 2)} == {1e-3}
     and all(order(compared("ANSFTSMC tanh, eps=0.01", j, "TV(tau)")) == order(compared("ANSFTSMC (39)", j, "TV(tau)"))
             for j in (1, 2))),
    ("docs/comparisons.md", "`b_hat_start` defaults to 0.1 each",
     lambda: defaults("ANSFTSMC", **{f"b_hat_start[{i}]": 0.1 for i in (1, 2, 3)})),
]

CONTROLLERS = ("ANSFTSMC", "NSTSMC", "NSFTSMC", "CTC")


def c_define(file, name):
    return int(re.search(rf"#define {name} (\d+)", (ROOT / "fmu_build" / "python" / "shim" / file).read_text()).group(1))


def bench_rows():
    text = (ROOT / "bench" / "RESULTS_engines.md").read_text()
    rows = [[c.strip() for c in line.split("|")[1:-1]] for line in text.splitlines() if line.startswith("| ")]
    return {row[0]: row for row in rows[1:]}


def bench_engines(case):
    """The largest difference of q from our Jacobi master that bench/RESULTS_engines.md gives for ``case``."""
    return bench_rows()[case][-1]


def bench_wall(case):
    return float(bench_rows()[case][1])


def ur5_scenario():
    return tomllib.loads((ROOT / "ansftsmc" / "scenarios" / "ur5.toml").read_text())


def ur5_move_end():
    plan = ur5_scenario()["parameters"]["reference"]
    return plan["move_start"] + plan["duration"]


def ur5_row(label):
    row = next(r for r in table("docs/robots.md", "ur5 comparison") if r["controller"].startswith(label))
    return numbers(row["max \\|e\\| for t ≥ 4.5 s, joints 1 to 6 [rad]"])


def compared(label, joint, header):
    row = next(r for r in table("docs/comparisons.md", "comparisons")
               if r["controller"].startswith(label) and r["joint"] == str(joint))
    return float(row[header])


def defaults(model, **expected):
    return all(math.isclose(documented_default(model, name), value) for name, value in expected.items())


def recommended(model):
    return {r["variable"].strip("`"): r["recommended"] for r in table("docs/fmus.md", f"variables {model.lower()}")
            if r["recommended"]}


def documented_default(model, variable):
    """The start value of ``variable`` in the generated variables table of ``model`` in docs/fmus.md."""
    for row in table("docs/fmus.md", f"variables {model.lower()}"):
        if row["variable"] == f"`{variable}`":
            return float(row["start"])
        folded = re.fullmatch(r"`(\w+)\[(\d+)\.\.(\d+)\]`", row["variable"])
        index = re.fullmatch(r"(\w+)\[(\d+)\]", variable)
        if folded and index and folded.group(1) == index.group(1) \
                and int(folded.group(2)) <= int(index.group(2)) <= int(folded.group(3)):
            starts = numbers(row["start"])
            return starts[0] if len(starts) == 1 else starts[int(index.group(2)) - int(folded.group(2))]
    raise AssertionError(f"docs/fmus.md shows no {model}.{variable}")


@pytest.mark.parametrize("page, text, check", CLAIMS, ids=[f"{c[0]}: {c[1][:40]}" for c in CLAIMS])
def test_each_number_the_prose_states_is_tied(page, text, check):
    def flat(x):
        return " ".join(x.split())
    assert flat(text) in flat((ROOT / page).read_text()), f"{page} no longer says {text!r}: update the claim in tests/test_docs.py"
    assert check(), f"{page}: {text!r} does not hold for the code (or its generated tables)"


# ---- the scenario examples --------------------------------------------------------------------------------

def toml_examples():
    for path in DOCUMENTS:
        for i, block in enumerate(re.findall(r"```toml\n(.*?)```", path.read_text(), re.DOTALL)):
            yield pytest.param(block, id=f"{path.name}-{i}")


@pytest.mark.slow
@pytest.mark.parametrize("text", list(toml_examples()))
def test_every_scenario_example_loads_and_runs_as_written(fmu_dir, tmp_path, text):
    from ansftsmc.paper import load
    from cosim import simulate
    data = tomllib.loads(text)            # valid TOML, as written
    path = tmp_path / "example.toml"
    path.write_text(text)
    scenario = load(str(path), fmu_dir=fmu_dir)
    assert not scenario.open_inputs, scenario.open_inputs
    result = simulate(scenario.system, stop_time=0.01, step_size=scenario.step_size, master=scenario.master)
    assert len(result) == round(0.01 / scenario.step_size) + 1
    assert data.get("name") in (None, scenario.name)


# ---- the pages as their readers meet them --------------------------------------------------------------------

def headings(text):
    text = re.sub(r"```.*?```", "", text, flags=re.DOTALL)          # a '#' comment in a code block is no heading
    return [(len(m.group(1)), m.group(2).strip()) for m in re.finditer(r"^(#{1,6}) (.+)$", text, re.MULTILINE)]


def slug(heading):
    """GitHub's anchor of a heading."""
    return re.sub(r"[^\w\- ]", "", heading.lower()).replace(" ", "-")


def anchors(path):
    seen, result = {}, set()
    for _, heading in headings(path.read_text()):
        base = slug(heading)
        n = seen.get(base, 0)
        result.add(base if n == 0 else f"{base}-{n}")
        seen[base] = n + 1
    return result


def words(heading):
    return re.sub(r"[^\w ]", " ", heading.lower()).split()


@pytest.mark.parametrize("path", DOCUMENTS, ids=[p.name for p in DOCUMENTS])
def test_one_title_that_no_section_repeats(path):
    found = headings(path.read_text())
    titles = [h for level, h in found if level == 1]
    assert len(titles) == 1 and found[0][0] == 1, f"{path.name}: one H1, first ({titles})"
    title = words(titles[0])
    for level, heading in found[1:]:
        section = words(heading)
        shorter = min(len(title), len(section))
        assert section[:shorter] != title[:shorter], f"{path.name}: {heading!r} repeats the title {titles[0]!r}"


ISSUE = re.compile(r"\bissues?\s*#?\s*\d|(?<![\w&/\])])#\d+\b", re.IGNORECASE)


@pytest.mark.parametrize("path", [*DOCUMENTS, ROOT / "tools" / "update_docs.py", ROOT / "ansftsmc" / "documented.py"],
                         ids=lambda p: p.name)
def test_no_issue_numbers(path):
    # the users have no such tracker: what an issue asked for is said as what the code does
    hits = [line for line in path.read_text().splitlines() if ISSUE.search(line)]
    assert not hits, hits


def test_every_page_is_in_the_readmes_index():
    readme = (ROOT / "README.md").read_text()
    index = readme[readme.index("## Documentation"):]
    listed = set(re.findall(r"\]\((docs/[\w-]+\.md)\)", index))
    assert listed == {f"docs/{p.name}" for p in (ROOT / "docs").glob("*.md")}


@pytest.mark.parametrize("path", DOCUMENTS, ids=[p.name for p in DOCUMENTS])
def test_every_relative_link_and_anchor_resolves(path):
    text = re.sub(r"```.*?```", "", path.read_text(), flags=re.DOTALL)
    for target in re.findall(r"\]\(([^)\s]+)\)", text):
        if re.match(r"[a-z]+://", target):
            continue
        file, _, anchor = target.partition("#")
        linked = (path.parent / file).resolve() if file else path
        assert linked.exists(), f"{path.name}: {target} does not exist"
        if anchor:
            assert anchor in anchors(linked), f"{path.name}: {target}: no such heading in {linked.name}"


@pytest.mark.parametrize("path", DOCUMENTS, ids=[p.name for p in DOCUMENTS])
def test_bench_figures_stay_in_bench(path):
    # a timing is one run on one machine: the pages link to bench/RESULTS*.md rather than copy it
    text = path.read_text()
    assert not re.search(r"\d\s*(µs|us|ms) per (macro )?step|runs/s|real-time factor \d", text), path.name


# ---- lists that must be the code's -------------------------------------------------------------------------

def test_robots_page_names_every_fmu_of_a_urdf_build():
    from ansftsmc.robots import ROBOT_MODELS
    text = (ROOT / "docs" / "robots.md").read_text()
    block = re.search(r"```\nansftsmc build --urdf my_arm\.urdf.*?```", text, re.DOTALL).group(0)
    assert re.findall(r"MyArm_(\w+)\.fmu", block) == list(ROBOT_MODELS)


def test_mutation_page_lists_every_group_and_its_files():
    config = tomllib.loads((ROOT / "tools" / "mutation.toml").read_text())
    text = (ROOT / "docs" / "mutation_testing.md").read_text()
    rows = {m.group(1): m.group(2) for m in re.finditer(r"^\| `(\w+)` \| [^|]* \| ([^|]*) \|", text, re.MULTILINE)}
    assert set(rows) == set(config["groups"])
    for group, spec in config["groups"].items():
        files = {target["path"] for target in spec["targets"]}
        assert set(re.findall(r"`([\w/]+\.(?:py|c|h))`", rows[group])) == files, group


def test_the_python_versions_stated_are_the_projects():
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    assert project["requires-python"] == ">=3.11"
    assert "Python 3.11 or newer" in (ROOT / "README.md").read_text()
    # the host interpreters a lean FMU is run from in the tests
    tree = ast.parse((ROOT / "tests" / "test_self_contained.py").read_text())
    versions = next(ast.literal_eval(d.args[1]) for node in ast.walk(tree) if isinstance(node, ast.FunctionDef)
                    for d in node.decorator_list if isinstance(d, ast.Call) and getattr(d.func, "attr", "") == "parametrize"
                    and d.args and ast.literal_eval(d.args[0]) == "version")
    stated = f"CPython {versions[0]} to {versions[-1]}"
    assert stated in (ROOT / "docs" / "fmus.md").read_text(), stated
