#!/usr/bin/env bash
# Times two ppsmc builds side by side: `ppsmc bench --json` alternately, ROUNDS times
# each, then the median ns/step of every case and the ratio new/old.
#   bash bench/side-by-side.sh OLD_BINARY NEW_BINARY [ROUNDS]
# Build the old one from a commit with e.g.
#   git worktree add /tmp/old COMMIT && cargo build --release --manifest-path /tmp/old/Cargo.toml
set -euo pipefail
old="$1"; new="$2"; rounds="${3:-5}"
tmp="$(mktemp -d)"; trap 'rm -rf "$tmp"' EXIT
for r in $(seq 1 "$rounds"); do
  "$old" bench --json >"$tmp/old.$r.json"
  "$new" bench --json >"$tmp/new.$r.json"
done
python3 - "$tmp" "$rounds" <<'PY'
import json, statistics, sys
tmp, rounds = sys.argv[1], int(sys.argv[2])
def load(kind):
    runs = [json.load(open(f"{tmp}/{kind}.{r}.json"))["cases"] for r in range(1, rounds + 1)]
    out = {}
    for cases in runs:
        for c in cases:
            key = (c["name"], c["law"], c["threads"], c.get("lanes", 1))
            out.setdefault(key, []).append(c["ns_per_step"])
    return {k: statistics.median(v) for k, v in out.items()}
old, new = load("old"), load("new")
print(f"{'case':<28} {'law':<16} {'thr':>3} {'lanes':>5} {'old ns':>8} {'new ns':>8} {'new/old':>8}")
for k in sorted(set(old) & set(new)):
    print(f"{k[0]:<28} {k[1]:<16} {k[2]:>3} {k[3]:>5} {old[k]:8.1f} {new[k]:8.1f} {new[k]/old[k]:8.2f}")
PY
