#!/bin/sh
# Copies a run's products into the repository: scene files, time series, histograms and
# `riser analyze` output, and with --checkpoint the newest checkpoint (an unfinished run
# continues from it with `riser resume DEST`, on any machine). Old checkpoints and VTK
# series are left out to keep the repository lean.
#   results/collect.sh RUN_DIR DEST [--checkpoint]
set -eu
run=$1; dest=$2; mkdir -p "$dest"
for f in scene.toml scene.original.toml timeseries.csv impacts.csv fluctuations.csv analyze.txt; do
  [ -f "$run/$f" ] && cp "$run/$f" "$dest/$f"
done
rm -rf "$dest/checkpoints"
if [ "${3:-}" = "--checkpoint" ]; then
  newest=$(ls "$run/checkpoints"/checkpoint-*.rkyv | sort | tail -1)
  mkdir -p "$dest/checkpoints" && cp "$newest" "$dest/checkpoints/"
fi
