#!/usr/bin/env bash
# Compile time of generated solvers: a release build of the hairhandle library with only the
# named solver compiled in, minus one with no generated solver at all (build.rs measurement
# aids HAIRHANDLE_ONLY_GENERATED and HAIRHANDLE_SKIP_GENERATED). Each build starts from a
# clean hairhandle (dependencies stay cached). Usage: codegen/compile-time.sh [N ...]
set -euo pipefail
cd "$(dirname "$0")/.."
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-target/compile-time}"
build() {
    cargo clean -q --release -p hairhandle
    local t0; t0=$(date +%s.%N)
    "$@" cargo build -q --release --lib
    awk -v a="$(date +%s.%N)" -v b="$t0" 'BEGIN { print a - b }'
}
cargo build -q --release --lib   # dependencies
base=$(build env HAIRHANDLE_SKIP_GENERATED=1)
echo "no generated solver: ${base} s"
echo "| N | solver | kernel + driver source (kB) | release build (s) | added by the solver (s) |"
echo "|---|---|---|---|---|"
for n in "${@:-1 2 5 10 20 30 50}"; do
    for m in $n; do
        name="n${m}-g4-uniform-full"
        t=$(build env HAIRHANDLE_ONLY_GENERATED="$name")
        kb=$(( ($(stat -c %s "generated/n${m}_g4_uniform_full.rs") + $(stat -c %s generated/kernels_g4_drag_rotinertia_contact.rs)) / 1024 ))
        printf '| %s | %s | %s | %.1f | %.1f |\n' "$m" "$name" "$kb" "$t" "$(awk -v a="$t" -v b="$base" 'BEGIN { print a - b }')"
    done
done
