#!/usr/bin/env bash
# Fingerprint of what `reproduce` and `accuracy` write, with the run-to-run timings removed, so
# that a change meant to keep behaviour (a refactor) can be checked byte for byte:
#
#   bash tools/identity.sh > /tmp/before.txt      # on the old revision
#   bash tools/identity.sh --check /tmp/before.txt  # on the new one: exits 1 on any difference
#
# Compared: reproduce's fig11.png, fig12.png, fig13.png, report.json (without "wall_seconds")
# and report.md (without its "Wall time" line); accuracy's accuracy.json without its
# "seconds" fields and work_precision.csv without its seconds column. Not compared, because
# they hold measured times: accuracy.md (its tables quote µs and choose by cost) and
# work_precision.png (its x axis is time). `--quick` runs both commands in their quick forms.
set -euo pipefail
cd "$(dirname "$0")/.."
quick=()
check=""
while [ $# -gt 0 ]; do
    case "$1" in
        --quick) quick=(--quick) ;;
        --check) check="$2"; shift ;;
        *) echo "usage: tools/identity.sh [--quick] [--check FILE]" >&2; exit 2 ;;
    esac
    shift
done
cargo build --release --quiet --bin saltation >&2
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
target/release/saltation reproduce "${quick[@]}" --out "$tmp/r" >/dev/null 2>&1
target/release/saltation accuracy "${quick[@]}" --out "$tmp/a" >/dev/null 2>&1
mkdir "$tmp/n"
cp "$tmp/r/fig11.png" "$tmp/r/fig12.png" "$tmp/r/fig13.png" "$tmp/n/"
jq -S 'del(.wall_seconds)' "$tmp/r/report.json" >"$tmp/n/report.json"
grep -v '^Wall time' "$tmp/r/report.md" >"$tmp/n/report.md"
jq -S 'walk(if type == "object" then del(.seconds) else . end)' "$tmp/a/accuracy.json" \
    >"$tmp/n/accuracy.json"
# The seconds column of the CSV, found by its header.
awk -F, 'NR == 1 { for (i = 1; i <= NF; i++) if ($i == "seconds") s = i }
         { out = ""; for (i = 1; i <= NF; i++) if (i != s) out = out (out == "" ? "" : ",") $i; print out }' \
    "$tmp/a/work_precision.csv" >"$tmp/n/work_precision.csv"
(cd "$tmp/n" && sha256sum fig11.png fig12.png fig13.png report.json report.md accuracy.json \
    work_precision.csv) >"$tmp/sums.txt"
if [ -n "$check" ]; then
    if diff "$check" "$tmp/sums.txt" >&2; then
        echo "identical: every compared output matches $check" >&2
    else
        echo "DIFFERENT: the lines above differ from $check" >&2
        exit 1
    fi
else
    cat "$tmp/sums.txt"
fi
