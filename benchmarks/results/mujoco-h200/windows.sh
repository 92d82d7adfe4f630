#!/usr/bin/env bash
# Paired differences of the H200 run (session 30) per suite and profile over the whole
# run and over the first 30 / last 10 iterations (Hopper and HalfCheetah's CPU runs
# adapted 30 iterations):  bash benchmarks/results/mujoco-h200/windows.sh
set -euo pipefail
D=benchmarks/results/mujoco-h200
PY=${PY:-.venv/bin/python}
{
  echo "# Paired differences by window, H200 run of session 30 (\`bash $D/windows.sh\`)"
  for s in reacher-I reacher-II reacher-III swimmer hopper halfcheetah; do
    for p in public-code paper; do
      for w in "" "--to-iteration 30" "--from-iteration 90"; do
        echo
        echo "## $s, \`$p\`, ${w:-all iterations}"
        echo
        # shellcheck disable=SC2086
        $PY benchmarks/paired.py "$D/$s" --profile "$p" \
          --pairs proposed:pretrained,pretrained:random,prpg:random,proposed-ref:pretrained $w |
          grep '^|'
      done
    done
  done
} > "$D/windows.md"
echo "wrote $D/windows.md"
