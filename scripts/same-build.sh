#!/usr/bin/env bash
# Checks that the README's two commands share one dependency build: the dependencies
# `cargo build --release --bin bikeloop` (what `cargo run --release -- run` builds) and
# `cargo test --release --workspace` (scripts/test.sh) compile must be the same artifacts
# (same hashes, so the same features). Run on a warm target dir it builds nothing new
# when they agree; it prints the crates that differ and exits 1 otherwise.
set -euo pipefail
cd "$(dirname "$0")/.."
run=$(mktemp) test=$(mktemp)
trap 'rm -f "$run" "$test"' EXIT
cargo build --release --locked --bin bikeloop --message-format=json >"$run"
cargo test --release --locked --workspace --no-run --message-format=json >"$test"
python3 - "$run" "$test" <<'PY'
import json, sys
def artifacts(path):
    out = {}
    for line in open(path):
        try:
            m = json.loads(line)
        except ValueError:
            continue
        if m.get("reason") == "compiler-artifact" and "path+file" not in m["package_id"]:
            out.setdefault(m["package_id"], set()).update(f.rsplit("/", 1)[-1] for f in m["filenames"])
    return out
run, test = artifacts(sys.argv[1]), artifacts(sys.argv[2])
# The test build may hold more copies of a crate (another feature set for a test-only
# dependent); what matters is that every artifact the run builds is one the test builds.
differ = sorted(k.rsplit("#", 1)[-1] for k in run if k in test and not run[k] <= test[k])
if differ:
    print(f"same-build.sh: {len(differ)} dependencies are built differently for run and test: {', '.join(differ)}")
    sys.exit(1)
print(f"same-build.sh: the run's {len(run)} dependencies are the test build's")
PY
