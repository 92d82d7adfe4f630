#!/usr/bin/env bash
# A GPU call carries the working tree (tracked and untracked-not-ignored files) and its
# `carry` paths, at most 64 MiB together. Since session 27 (2026-12-21) the tracked tree
# (47.6 MB) and .whl-mjx/ (18.8 MB) are over that line, so a MuJoCo call moves the CPU-only
# result folders, which no GPU script, test or library module reads, out of the checkout for
# the call and back after it:
#   bash benchmarks/gpu_tree.sh size   what a call with .whl-mjx would carry, against 64 MiB
#   bash benchmarks/gpu_tree.sh out    move them to $STASH (default /tmp/irljax-stash)
#   bash benchmarks/gpu_tree.sh in     put them back (then `git status` is as before)
# Never commit, and never edit those folders, while they are out.
set -euo pipefail
cd "$(dirname "$0")/.."
STASH=${STASH:-/tmp/irljax-stash}
MOVE=(benchmarks/results/mujoco-cpu-20changes)
bytes() { git ls-files -z | xargs -0 du -cb 2>/dev/null | tail -1 | cut -f1; }
case ${1:-} in
  size)
    t=$(bytes)
    w=$( [ -d .whl-mjx ] && du -cb .whl-mjx/* | tail -1 | cut -f1 || echo 0)
    m=0
    for d in "${MOVE[@]}"; do [ -d "$d" ] && m=$((m + $(du -sb "$d" | cut -f1))); done
    echo "tracked $t B (present), .whl-mjx $w B, movable $m B; limit $((64 << 20)) B"
    echo "with .whl-mjx: $((t + w)) B as is, $((t + w - m)) B with the folders out" ;;
  out)
    mkdir -p "$STASH"
    for d in "${MOVE[@]}"; do
      [ -e "$STASH/$(basename "$d")" ] && { echo "$STASH/$(basename "$d") exists: run 'in' first" >&2; exit 2; }
      [ -d "$d" ] && mv "$d" "$STASH/"
    done
    echo "moved out: ${MOVE[*]} -> $STASH" ;;
  in)
    for d in "${MOVE[@]}"; do
      if [ -d "$STASH/$(basename "$d")" ]; then
        [ -e "$d" ] && { echo "$d exists here and in $STASH: resolve by hand" >&2; exit 2; }
        mv "$STASH/$(basename "$d")" "$(dirname "$d")/"
      fi
    done
    echo "back in; git status --short: $(git status --short | wc -l) lines" ;;
  *) echo "usage: bash benchmarks/gpu_tree.sh size|out|in" >&2; exit 2 ;;
esac
