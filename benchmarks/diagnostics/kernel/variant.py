"""A kernel variant that was measured and not kept, rebuilt as a source file for abcalls.py.

usage: variant.py NAME OUT.c      NAME: a patch in variants/ (calm, cold, sink, notest, clock), applied to the
batch.c it was written against (BASE_REV, or its own in REVS, read with git show), e.g.

    python variant.py calm /tmp/calm.c
    CALLS=200 python abcalls.py "/tmp/calm.c:-DPGR_NO_CALM" /tmp/calm.c

calm: the plain step without a test in the 15 samples after the first of a segment where a bound proves that no
rule can fire (PGR_NO_CALM: the same source without it); cold: the rules out of the loop's line; sink: the plain
step's test computed (its result stored to a volatile byte) but every vector on the plain step, the rules left out
(not a correct kernel); notest: no test and no rules (not correct). BENCHMARKS.md, "Two vectors side by side",
gives their figures. clock: the robot's clock stored once a segment instead of once a sample (correct: the
kernel's tests pass with it; BENCHMARKS.md, "On a machine without AVX-512")."""

import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

BASE_REV = "56e966a"
REVS = {"clock": "293ab05"}  # the variants written against a later batch.c
HERE = Path(__file__).resolve().parent


def main(name: str, out: str) -> None:
    patch = HERE / "variants" / f"{name}.patch"
    if not patch.is_file():
        known = ", ".join(sorted(p.stem for p in (HERE / "variants").glob("*.patch")))
        sys.exit(f"variant.py: no variant {name!r} (known: {known})")
    rev = REVS.get(name, BASE_REV)
    got = subprocess.run(["git", "show", f"{rev}:src/pgr/batch/batch.c"], cwd=HERE, capture_output=True, text=True)
    if got.returncode != 0:
        sys.exit(f"variant.py: cannot read batch.c at {rev} (a clone with the project's history is needed)")
    with tempfile.TemporaryDirectory() as td:
        (Path(td) / "batch.c").write_text(got.stdout)
        if subprocess.run(["git", "apply", "-p1", str(patch)], cwd=td).returncode != 0:
            sys.exit(f"variant.py: {patch.name} does not apply to batch.c at {rev}")
        try:
            shutil.copyfile(Path(td) / "batch.c", out)
        except OSError as exc:
            sys.exit(f"variant.py: cannot write {out}: {exc.strerror}")


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    main(sys.argv[1], sys.argv[2])
