#!/bin/sh
# SIGTERM ends compress_sample after its next converged increment with a checkpoint (exit
# status 3, the reason said), and --resume continues the run to its target.
# Usage: interrupt.sh COMPRESS_SAMPLE FOLDER
set -u
bin=$1
out=$2
rm -rf "$out" "$out.log"
mkdir -p "$(dirname "$out")"
"$bin" --box 0.5 --compression 0.5 --no-plots --out "$out" > "$out.log" 2>&1 &
pid=$!
n=0
until grep -q '^increment 2:' "$out.log" 2>/dev/null; do
    n=$((n + 1))
    if [ "$n" -gt 600 ] || ! kill -0 "$pid" 2>/dev/null; then
        echo "no second increment within a minute"; cat "$out.log"; exit 1
    fi
    sleep 0.1
done
kill -TERM "$pid"
wait "$pid"
rc=$?
cat "$out.log"
[ "$rc" -eq 3 ] || { echo "exit status $rc, expected 3"; exit 1; }
grep -q 'interrupted after increment' "$out.log" || { echo "no interruption message"; exit 1; }
grep -q 'of the target' "$out.log" || { echo "no share of the target in the progress lines"; exit 1; }
"$bin" --resume "$out" --no-plots --quiet || { echo "the resumed run failed"; exit 1; }
grep -q '"completed": true' "$out/summary.json" || { echo "the resumed run did not finish"; exit 1; }
echo "interrupted, then resumed to the target"
