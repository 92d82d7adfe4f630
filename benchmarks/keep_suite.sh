#!/usr/bin/env bash
# What a hand-run CPU record commits of one suite folder of `irljax run`: its tables,
# manifest, summary and Fig. 10 (recompressed losslessly by optipng), and runs.csv gzipped
# with no name or time in the header (the same bytes on every run). Checkpoints and chunks
# stay behind (they are large, and the run table holds every score).
#   bash benchmarks/keep_suite.sh SRC_SUITE_FOLDER DEST_FOLDER
set -euo pipefail
[ $# -eq 2 ] || { echo "usage: bash benchmarks/keep_suite.sh SRC DEST" >&2; exit 2; }
src=$1 dest=$2
[ -f "$src/runs.csv" ] || { echo "$src: no runs.csv (not a finished suite folder)" >&2; exit 2; }
mkdir -p "$dest"
cp "$src"/{fig10.png,manifest.json,summary.json,tables.md} "$dest"/
gzip -9 -n -c "$src/runs.csv" > "$dest/runs.csv.gz"
if command -v optipng >/dev/null; then
  optipng -quiet -o2 -strip all "$dest/fig10.png"
else
  echo "keep_suite.sh: optipng not found (apt-get install optipng): $dest/fig10.png kept as rendered" >&2
fi
