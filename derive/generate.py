"""Regenerate ``generated/`` from the built-in topologies, or check that it is up to date.

    python derive/generate.py            # write generated/
    python derive/generate.py --check    # regenerate into a temporary folder and compare

Everything under generated/ comes from here; never edit it by hand.
"""

from __future__ import annotations

import argparse
import filecmp
import sys
import tempfile
from pathlib import Path

from gearsym import codegen
from gearsym.builtins import BUILTINS
from gearsym.symbolic.topology import load

ROOT = Path(__file__).resolve().parent.parent
TARGET = ROOT / "generated"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true",
                        help="compare a fresh generation with generated/ byte for byte")
    parser.add_argument("--out", type=Path, default=TARGET, help="target folder")
    args = parser.parse_args()
    files = codegen.builtin_files([load(name) for name in BUILTINS])
    if not args.check:
        for path in codegen.write(files, args.out):
            print(path.relative_to(args.out))
        return 0
    with tempfile.TemporaryDirectory() as tmp:
        codegen.write(files, Path(tmp))
        stale = [rel for rel in files if not (args.out / rel).is_file()
                 or not filecmp.cmp(Path(tmp) / rel, args.out / rel, shallow=False)]
        extra = sorted(str(p.relative_to(args.out)) for p in args.out.rglob("*")
                       if p.is_file() and "__pycache__" not in p.parts
                       and str(p.relative_to(args.out)) not in files)
    for rel in stale:
        print(f"generated/{rel} differs from a fresh derivation", file=sys.stderr)
    for rel in extra:
        print(f"generated/{rel} is not produced by derive/generate.py", file=sys.stderr)
    if stale or extra:
        print("run `make generate` and commit the result", file=sys.stderr)
        return 1
    print(f"generated/ is up to date ({len(files)} files)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
