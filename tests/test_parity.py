"""Parity with the authors' code (slow): the public-code profile on the authors' Type I
demo change, against the return their repo stores for each of the six methods.

Their stored number is ONE trial, so it is compared with the spread of one of our seeds
(a 2-sd prediction interval, sd * sqrt(1 + 1/n)); benchmarks/parity.py also reports the
stricter comparison with our mean's s.e. (RESULTS.md section 0.2).
"""

import json
import pathlib

import numpy as np
import pytest

ROOT = pathlib.Path(__file__).resolve().parent.parent


@pytest.mark.slow
def test_public_code_profile_matches_authors_type1_demo():
    import parity

    authors = json.loads((ROOT / "benchmarks/parity/authors_demos.json").read_text())
    res = {"I": parity.run_type("I", seeds=6)}
    rows = parity.compare(res, authors)
    bad = [r for r in rows if not r["within_2sd_one_trial"]]
    assert not bad, bad
    # the ordering the paper reports holds under the authors' code
    m = {k: v["mean"] for k, v in res["I"]["methods"].items()}
    assert m["proposed"] > m["pretrained"] > m["random"]
    assert np.isfinite(list(m.values())).all()
