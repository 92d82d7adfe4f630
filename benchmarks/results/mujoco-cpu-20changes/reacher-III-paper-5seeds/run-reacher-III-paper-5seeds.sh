set -x
while pgrep -f "bash /tmp/r2s/run.sh" >/dev/null; do sleep 20; done
cd /tmp/cpuw
# CPU, session 18 (2026-12-19), code of commit 20bcfc2 (the sweep unchanged since 8a128af)
( time .venv/bin/python -m irljax run reacher-III --profiles paper --methods pretrained,proposed,proposed-ref --changes 4 --seeds 5 --quiet --iterations 500 --pretrain-iterations 500 --out /tmp/rps/reacher-III ) > /tmp/rps/log-reacher-III-paper-5seeds.txt 2>&1
