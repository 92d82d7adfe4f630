set -x
cd /tmp/cpuw
# CPU, session 18 (2026-12-18), code of commit 20bcfc2 (the sweep unchanged since 8a128af)
( time .venv/bin/python -m irljax run reacher-II --profiles public-code --methods random,pretrained,proposed --changes 4 --seeds 5 --quiet --iterations 500 --pretrain-iterations 500 --set max_grad_norm=20 --out /tmp/r2s/reacher-II ) > /tmp/r2s/log-reacher-II-5seeds.txt 2>&1
# CPU, session 18 (2026-12-18), code of commit 20bcfc2 (the sweep unchanged since 8a128af)
( time .venv/bin/python -m irljax run reacher-III --profiles public-code --methods random,pretrained,proposed --changes 4 --seeds 5 --quiet --iterations 500 --pretrain-iterations 500 --set max_grad_norm=20 --out /tmp/r2s/reacher-III ) > /tmp/r2s/log-reacher-III-5seeds.txt 2>&1
