"""Does a 20-change x 1-seed sweep repeat a 4-change x 5-seed one on their common runs?
Per (method, change) the mean return over all iterations of seed 0, changes 0-3, in A
(the 20-change runs.csv.gz) and in the B files (the 4 x 5 sweep's folders, any number,
each contributing its methods), their difference, and the largest |difference|
(RESULTS 3.1, session 26).

    python seed0-runs.py A/runs.csv.gz B1/runs.csv.gz [B2/runs.csv.gz ...]
"""

import argparse

import pandas as pd


def seed0(path: str, changes: int) -> pd.Series:
    df = pd.read_csv(path)
    df = df[(df.seed == 0) & (df.change < changes)]
    return df.groupby(["method", "change"]).avg_return.mean()


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("a")
    p.add_argument("b", nargs="+")
    p.add_argument("--changes", type=int, default=4)
    args = p.parse_args()
    a = seed0(args.a, args.changes)
    b = pd.concat([seed0(f, args.changes) for f in args.b])
    d = pd.DataFrame({"A": a, "B": b}).dropna()
    d["A - B"] = d.A - d.B
    print(d.round(5).to_string())
    print(f"\n{len(d)} runs in both; largest |A - B|: {d['A - B'].abs().max():.2e}")


if __name__ == "__main__":
    main()
