"""Instructions per macro step of the paper loop in a C host (bench/paper_loop.c), counted by
valgrind's callgrind: this tree against another revision, one run.  Instruction counts do not
depend on the machine's load, so a change of a few per cent shows, which timings on a shared
machine hide.  The count per step is the difference of a 1500- and a 500-step run over 1000, so
start-up (Python's initialisation, the FMUs' imports) cancels.

    python bench/bench_instructions.py --base HEAD~1
"""
import argparse
import re
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent


def per_step(tree, folder):
    """Instructions per macro step with the lean FMUs of the source tree ``tree``."""
    code = ("import sys; sys.path[:0] = [sys.argv[1], sys.argv[1] + '/bench'];"
            "from ansftsmc.build import build_all; from bench_threads import LOOP_SOURCE, compile_c, unpack;"
            "from pathlib import Path; f = Path(sys.argv[2]);"
            "build_all(f / 'fmus', force=True, log=lambda *_: None, self_contained=False);"
            "compile_c(LOOP_SOURCE, f / 'loop'); print(' '.join(unpack(f / 'fmus', f / 'unzipped')))")
    done = subprocess.run([sys.executable, "-c", code, str(tree), str(folder)], capture_output=True, text=True,
                          env={"PYTHONPATH": str(tree), "PATH": "/usr/bin:/bin"}, check=True)
    dirs = done.stdout.split()
    counts = {}
    for steps in (500, 1500):
        run = subprocess.run(["valgrind", "--tool=callgrind", f"--callgrind-out-file={folder}/cg.{steps}",
                              str(folder / "loop"), "main", *dirs, str(steps)], capture_output=True, text=True)
        counts[steps] = int(re.search(r"Collected : (\d+)", run.stderr).group(1))
    return (counts[1500] - counts[500]) / 1000


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--base", default="HEAD", help="the revision to compare with (default HEAD)")
    options = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="bench_instructions_") as temp:
        temp = Path(temp)
        subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "-q", "--detach", str(temp / "base"),
                        options.base], check=True)
        try:
            base = per_step(temp / "base", temp / "base_run")
            this = per_step(ROOT, temp / "this_run")
        finally:
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(temp / "base")])
    print(f"paper loop in a C host, lean FMUs, instructions per macro step (callgrind):")
    print(f"| {options.base} | this tree | ratio |\n|---|---|---|\n| {base:,.0f} | {this:,.0f} | {this / base:.3f} |")


if __name__ == "__main__":
    main()
