#!/usr/bin/env bash
# The wheels a GPU call needs, out of .whl/ (../shared/device/fetch-wheels.sh) into
# .whl-mjx/ (hard links, git-ignored): a call carries at most 64 MiB with the working
# tree, and since 2026-12-18 the tree (33 MB) and all of .whl/ (33 MB) no longer fit.
# Left out: MuJoCo's viewer and renderers (mujoco-studio, its wasm, pyopengl,
# websockets; mujoco imports them inside try/except ImportError) and brax's web viewer
# (flask, flask-cors, itsdangerous, blinker). Nothing of irljax or envs imports them.
#   bash benchmarks/gpu_wheels.sh   then carry [".whl-mjx"] and install .whl-mjx/*.whl
set -euo pipefail
[ -d .whl ] || { echo "no .whl/: run ../shared/device/fetch-wheels.sh first" >&2; exit 2; }
rm -rf .whl-mjx && mkdir .whl-mjx
n=0
for w in .whl/*.whl; do
  case $(basename "$w") in
    mujoco_studio*|pyopengl-*|websockets-*|flask-*|flask_cors-*|itsdangerous-*|blinker-*) continue ;;
  esac
  ln "$w" .whl-mjx/ 2>/dev/null || cp "$w" .whl-mjx/
  n=$((n + 1))
done
for need in brax- mujoco- mujoco_core- mujoco_mjx- glfw- trimesh-; do
  ls .whl-mjx/"$need"*.whl >/dev/null 2>&1 || { echo "missing $need wheel in .whl/" >&2; exit 2; }
done
echo "$n wheels in .whl-mjx/ ($(du -sh .whl-mjx | cut -f1))"
