#!/usr/bin/env bash
# Where `saltation reproduce` spends its time: a `perf record` sampling profile, with the
# symbols grouped into the README's buckets. Writes figures/studies/profile_reproduce.md (or
# the path given as $1) and prints it.
#
#   bash tools/profile_reproduce.sh
#
# Needs Linux `perf` (Debian: `apt-get install linux-perf`) and permission to sample user
# code (kernel.perf_event_paranoid ≤ 2). Builds the release binary first (the release
# profile keeps debug info, so symbols resolve). The percentages are shares of the samples
# of the whole process (all threads), so they vary a little from run to run and with the
# machine's load; the buckets are coarse because much of the code is inlined into a few
# symbols (the per-window loop of the contact search is inlined into
# `run_world_with_progress`).
set -euo pipefail
cd "$(dirname "$0")/.."
out="${1:-figures/studies/profile_reproduce.md}"
command -v perf >/dev/null || { echo "perf not found (apt-get install linux-perf)" >&2; exit 1; }
cargo build --release --bin saltation >&2
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
perf record -F 999 -o "$tmp/perf.data" -- target/release/saltation reproduce --out "$tmp/figures" \
    >"$tmp/reproduce.txt" 2>&1
perf report -i "$tmp/perf.data" --no-children --sort symbol --stdio 2>/dev/null \
    | awk '/^ +[0-9.]+%/ { p = $1; sub("%", "", p); $1 = ""; $2 = ""; sub(/^ +/, ""); sub(/ +- +- *$/, ""); print p "\t" $0 }' \
    >"$tmp/symbols.tsv"

# Bucket of a symbol (first match wins).
bucket() {
    case "$1" in
        *world::Slot*state_at*|*run_world*|*earliest_contact*|*broad::sweep*|*slice::sort*|\
        *hypot*|*hash_one*|*HashMap*|*Slot*push_record*|*Slot*push_event*|*World*)
            echo "contact search between grains (Hermite evaluation of the records, the per-window loop, sorting, pair bookkeeping)" ;;
        *memmove*|*memcpy*|*clone_from*|*Clone*clone*)
            echo "copying checkpoints and records (memmove, clone_from)" ;;
        *Flight::acceleration*|*physics::*|*ieee754_log*|*ieee754_exp*|log@*|exp@*|*ieee754_atan2*)
            echo "right-hand side (forces: logarithms, exponentials)" ;;
        *dopri5::Dopri5*|*ieee754_pow*|pow@*)
            echo "Dopri5's own arithmetic (stages, error norm, controller, dense output)" ;;
        *integrators::driver*|*GrainSystem*guards*|*GrainSystem*reset*|*Slot*advance*)
            echo "event detection and location, resets, the driver" ;;
        *png::*|*plotters*|*ab_glyph*|*miniz*|*fdeflate*|*crc32*|*adler*)
            echo "figures (plotters, PNG encoding)" ;;
        "[k] "*)
            echo "kernel" ;;
        *)
            echo "other" ;;
    esac
}

: >"$tmp/buckets.tsv"
while IFS=$'\t' read -r pct sym; do
    printf '%s\t%s\n' "$(bucket "$sym")" "$pct" >>"$tmp/buckets.tsv"
done <"$tmp/symbols.tsv"

{
    echo "# Profile of \`saltation reproduce\`"
    echo
    echo "Written by \`bash tools/profile_reproduce.sh\` on $(date -u +%Y-%m-%d), commit $(git rev-parse --short HEAD)$(git diff --quiet HEAD -- src Cargo.toml Cargo.lock || echo ' (with uncommitted changes to src)'),"
    echo "$(perf --version), $(nproc) cores. \`perf record -F 999\` over the whole run of"
    echo "\`saltation reproduce\` (full matrix, seed 1, all threads): $(grep -o '[0-9]* conditions in [0-9.]* s' "$tmp/reproduce.txt" || echo 'see reproduce output')."
    echo "Shares of all samples; symbols grouped by \`tools/profile_reproduce.sh\`'s \`bucket\` (inlined code counts"
    echo "under the function it was inlined into)."
    echo
    echo "| where | share of samples |"
    echo "|---|---|"
    awk -F'\t' '{ s[$1] += $2 } END { for (k in s) printf "%.1f\t%s\n", s[k], k }' "$tmp/buckets.tsv" \
        | sort -t$'\t' -k1,1 -rn | awk -F'\t' '{ printf "| %s | %.0f %% |\n", $2, $1 }'
    echo
    echo "The 25 heaviest symbols:"
    echo
    echo "| share | symbol |"
    echo "|---|---|"
    head -25 "$tmp/symbols.tsv" | awk -F'\t' '{ gsub(/\|/, "\\|", $2); printf "| %s %% | `%s` |\n", $1, $2 }'
} >"$out"
cat "$out"
echo "wrote $out" >&2
