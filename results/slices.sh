#!/bin/sh
# The paper's Fig. 3d (W = 30 ... 110 d at t = 3 s) and Fig. 1 (W = 60 d at t = 4 s) need
# states the finished runs did not keep. Runs are deterministic (a rerun of W = 30 d by
# riser f1bf6cb matches the committed time series in every physical column), so this
# reruns a member from its scene to UNTIL in WORK/NAME (resuming a rerun left there),
# draws its slab, and keeps the state in results/paper/slices/NAME/ for the row figure
#   riser snapshot results/paper/slices/paper_w30 ... --colour agglomerate --out FIG
# (delete those states once the figure is drawn). Run from the repository's root:
#   results/slices.sh WORK NAME [UNTIL]       e.g. results/slices.sh /work/runs/slices paper_w30 3.0
set -eu
work=$1; name=$2; until=${3:-3.0}
riser=${RISER:-target/release/riser}
dir=$work/$name
mkdir -p "$work"
if [ -d "$dir/checkpoints" ]; then
  $riser --threads 1 resume "$dir" --until "$until" --checkpoint-seconds 900 --keep 1
else
  $riser --threads 1 run "scenes/$name.toml" --out "$dir" --until "$until" --checkpoint-seconds 900 --keep 1
fi
$riser snapshot "$dir" --colour agglomerate --out "results/paper/figures/slices/${name}_t${until}s.png"
keep=results/paper/slices/$name
sh results/collect.sh "$dir" "$keep" --checkpoint
rm -f "$keep/timeseries.csv" "$keep/impacts.csv" "$keep/fluctuations.csv" "$keep/analyze.txt"
