#!/usr/bin/env python3
"""Compares two golden trees number by number: for every file that differs, the text
with its numbers taken out must be the same, and the numbers are compared pairwise
(relative difference |a - b| / max(|a|, |b|), exact zeros equal). Prints the largest
relative difference per file and overall; exits 1 if any file differs other than in
numbers or by more than the tolerance.

  python3 bench/golden_diff.py OLD_DIR NEW_DIR [TOL=1e-12]
"""
import re
import sys
from pathlib import Path

NUM = re.compile(r"-?(?:\d+\.\d*|\.\d+|\d+)(?:[eE][-+]?\d+)?")


def split(text):
    return NUM.sub("#", text), [float(m) for m in NUM.findall(text)]


def main():
    old, new = Path(sys.argv[1]), Path(sys.argv[2])
    tol = float(sys.argv[3]) if len(sys.argv) > 3 else 1e-12
    worst, bad, changed = 0.0, [], []
    files = sorted({p.relative_to(old) for p in old.rglob("*") if p.is_file()}
                   | {p.relative_to(new) for p in new.rglob("*") if p.is_file()})
    for rel in files:
        a, b = old / rel, new / rel
        if not a.exists() or not b.exists():
            bad.append(f"{rel}: only in {'new' if b.exists() else 'old'}")
            continue
        ta, tb = a.read_text(), b.read_text()
        if ta == tb:
            continue
        changed.append(str(rel))
        sa, na = split(ta)
        sb, nb = split(tb)
        if sa != sb or len(na) != len(nb):
            bad.append(f"{rel}: differs other than in numbers")
            continue
        w = 0.0
        for x, y in zip(na, nb):
            if x != y:
                w = max(w, abs(x - y) / max(abs(x), abs(y)))
        worst = max(worst, w)
        print(f"{rel}: max rel diff {w:.2e}")
        if w > tol:
            bad.append(f"{rel}: max rel diff {w:.2e} > {tol:g}")
    print(f"{len(changed)} files changed; max rel diff over all their numbers {worst:.2e}")
    if bad:
        print("\n".join(bad))
        sys.exit(1)


if __name__ == "__main__":
    main()
