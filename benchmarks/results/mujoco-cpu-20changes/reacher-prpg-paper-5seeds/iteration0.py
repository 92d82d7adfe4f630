"""Pretrained's iteration-0 return per change (the pretrained policy itself, before any
adaptation) in two results folders, mean over seeds or one seed: which changes' pretrained
policies two machines' sweeps differ on (RESULTS 3, session 21).

    python iteration0.py A/runs.csv.gz B/runs.csv.gz [--seed S] [--profile P]

--profile P: that profile's rows only (a folder of several profiles, e.g. session 13's
HalfCheetah, would otherwise be averaged over them).
"""

import argparse

import pandas as pd


def iteration0(path: str, seed: int | None, profile: str | None = None) -> pd.Series:
    df = pd.read_csv(path)
    df = df[(df.method == "pretrained") & (df.iteration == 0)]
    if profile is not None:
        df = df[df.profile == profile]
        if df.empty:
            raise SystemExit(f"{path}: no Pretrained rows of profile {profile!r}")
    if seed is not None:
        df = df[df.seed == seed]
    return df.groupby("change").avg_return.mean()


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("a")
    p.add_argument("b")
    p.add_argument("--seed", type=int, default=None)
    p.add_argument("--profile", default=None)
    args = p.parse_args()
    a = iteration0(args.a, args.seed, args.profile)
    b = iteration0(args.b, args.seed, args.profile)
    print(pd.DataFrame({"A": a, "B": b, "A - B": a - b}).round(5).to_string())


if __name__ == "__main__":
    main()
