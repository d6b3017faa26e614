#!/usr/bin/env bash
# Screening speed against the shard count: the bundled space's designs screened as 1, 2 and 4
# local shard processes run at once (each one rayon thread, as a batch-scheduler task with one
# CPU), then merged. Prints per run the batch's wall time and designs/s, and each shard's wall
# and CPU (user + system) time: on a machine shared with other work the CPU time per shard is
# the figure that shows the split (it falls as 1/n when the screening scales linearly).
#
#   benches/explore-shards.sh [designs] [shard counts...]     (default: 4096 designs; 1 2 4)
#
# Needs the release xtask (`cargo build --release -p xtask`). Writes only under a temporary
# folder, removed on exit.
set -euo pipefail
cd "$(dirname "$0")/.."
designs="${1:-4096}"
shift || true
counts=("${@:-1 2 4}")
[ "${#counts[@]}" -eq 1 ] && read -r -a counts <<< "${counts[0]}"
bin=target/release/xtask
[ -x "$bin" ] || { echo "explore-shards: build it first: cargo build --release -p xtask" >&2; exit 2; }
command -v /usr/bin/time >/dev/null || { echo "explore-shards: needs /usr/bin/time" >&2; exit 2; }
work="$(mktemp -d /tmp/explore-shards.XXXXXX)"
trap 'rm -rf "$work"' EXIT
space=spaces/paper_machines.toml
echo "space $space, $designs designs, $(nproc) cores, load $(cut -d' ' -f1-3 /proc/loadavg)"
printf '%-7s %-10s %-12s %s\n' shards "wall (s)" "designs/s" "per shard: wall / CPU (s)"
for n in "${counts[@]}"; do
    out="$work/n$n"
    t0=$(date +%s.%N)
    pids=()
    for ((i = 0; i < n; i++)); do
        RAYON_NUM_THREADS=1 /usr/bin/time -f "%e %U %S" -o "$work/time-$n-$i" \
            "$bin" explore --space "$space" --out "$out" --designs "$designs" --shard "$i/$n" \
            > "$work/log-$n-$i" &
        pids+=($!)
    done
    for p in "${pids[@]}"; do wait "$p"; done
    t1=$(date +%s.%N)
    per=""
    for ((i = 0; i < n; i++)); do
        read -r e u s < "$work/time-$n-$i"
        per+="$(awk -v e="$e" -v u="$u" -v s="$s" 'BEGIN { printf "%.2f / %.2f", e, u + s }')  "
    done
    awk -v n="$n" -v a="$t0" -v b="$t1" -v d="$designs" -v per="$per" \
        'BEGIN { w = b - a; printf "%-7d %-10.2f %-12.0f %s\n", n, w, d / w, per }'
    "$bin" explore merge --out "$out" --validate 0 > /dev/null
done
# The merged studies are the same bytes whatever the split.
for n in "${counts[@]}"; do
    diff -r -q -x shards "$work/n${counts[0]}" "$work/n$n" > /dev/null \
        || { echo "explore-shards: the $n-shard study differs from the ${counts[0]}-shard one" >&2; exit 1; }
done
echo "merged studies identical for ${counts[*]} shards"
