"""Write the generated tables of the documents (ansftsmc/documented.py) from the current code.

Run:  python tools/update_docs.py [--build-dir build/fmus]
"""
import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--build-dir", default=str(ROOT / "build" / "fmus"))
    args = parser.parse_args()
    from ansftsmc.build import build_all
    from ansftsmc.documented import ROOT as DOCS_ROOT, TABLES, write
    from ansftsmc.robots import build_robot, shipped_urdf

    build_all(args.build_dir, log=lambda *_: None)
    build_robot(shipped_urdf("ur5"), args.build_dir, name="UR5", log=lambda *_: None)
    by_document = {}
    for name, (document, table) in TABLES.items():
        by_document.setdefault(document, {})[name] = table(args.build_dir)
        print(f"{document}: {name}")
    for document, tables in by_document.items():
        write(DOCS_ROOT / document, tables)


if __name__ == "__main__":
    main()
