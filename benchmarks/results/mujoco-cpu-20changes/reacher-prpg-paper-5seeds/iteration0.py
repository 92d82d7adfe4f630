"""Pretrained's iteration-0 return per change (the pretrained policy itself, before any
adaptation) in two results folders, mean over seeds or one seed: which changes' pretrained
policies two machines' sweeps differ on (RESULTS 3, session 21).

    python iteration0.py A/runs.csv.gz B/runs.csv.gz [--seed S]
"""

import argparse

import pandas as pd


def iteration0(path: str, seed: int | None) -> pd.Series:
    df = pd.read_csv(path)
    df = df[(df.method == "pretrained") & (df.iteration == 0)]
    if seed is not None:
        df = df[df.seed == seed]
    return df.groupby("change").avg_return.mean()


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("a")
    p.add_argument("b")
    p.add_argument("--seed", type=int, default=None)
    args = p.parse_args()
    a, b = iteration0(args.a, args.seed), iteration0(args.b, args.seed)
    print(pd.DataFrame({"A": a, "B": b, "A - B": a - b}).round(5).to_string())


if __name__ == "__main__":
    main()
