"""The paper's numbers and the report's vocabulary, as data.

Wang, Li & Chen, "Incremental reinforcement learning in continuous spaces via policy
relaxation and importance weighting", IEEE TNNLS 2020: Tables I-V (SPEC section 5).
These are the PAPER's results, not ours; nothing here is computed.
"""

from __future__ import annotations

PAPER: dict = {
    "source": "Wang, Li & Chen, IEEE TNNLS 2020, Tables I-V (mean +- s.e. over 20 runs)",
    "changes": 20,
    "seeds": 5,
    # average return over all iterations, (mean, s.e.) over 20 changes
    "score": {
        "nav-I": {
            "random": (-61.89, 0.26),
            "pretrained": (-24.47, 0.78),
            "prpg": (-63.78, 1.01),
            "proposed": (-14.32, 0.43),
            "rwr1": (-24.45, 0.90),
            "rwr2": (-48.28, 1.81),
            "rwr3": (-30.84, 1.13),
        },
        "nav-II": {
            "random": (-52.18, 0.54),
            "pretrained": (-27.06, 1.00),
            "prpg": (-48.62, 0.95),
            "proposed": (-21.92, 0.87),
            "rwr1": (-26.56, 0.72),
            "rwr2": (-35.15, 1.63),
            "rwr3": (-28.92, 1.32),
        },
        "nav-III": {
            "random": (-66.89, 0.75),
            "pretrained": (-43.49, 3.54),
            "prpg": (-68.05, 0.85),
            "proposed": (-22.35, 0.66),
            "rwr1": (-37.47, 2.66),
            "rwr2": (-76.42, 4.43),
            "rwr3": (-53.64, 4.52),
        },
        "reacher-I": {
            "random": (-16.06, 0.28),
            "pretrained": (-12.31, 1.06),
            "prpg": (-15.86, 0.39),
            "proposed": (-6.14, 0.44),
        },
        "reacher-II": {
            "random": (-70.11, 1.99),
            "pretrained": (-27.72, 0.99),
            "prpg": (-69.30, 2.70),
            "proposed": (-14.62, 0.59),
        },
        "reacher-III": {
            "random": (-74.76, 3.75),
            "pretrained": (-31.25, 1.46),
            "prpg": (-82.30, 5.26),
            "proposed": (-13.76, 0.30),
        },
        # Table V prints no PRPG result for Swimmer and Hopper.
        "swimmer": {
            "random": (-101.04, 2.06),
            "pretrained": (-100.71, 1.13),
            "proposed": (-94.29, 1.60),
        },
        "hopper": {
            "random": (-83.06, 1.10),
            "pretrained": (-64.54, 4.97),  # printed "-64.541"
            "proposed": (-44.04, 3.56),
        },
        "halfcheetah": {
            "random": (-120.15, 12.03),
            "pretrained": (-47.23, 5.29),
            "prpg": (-116.41, 10.66),
            "proposed": (-39.46, 4.88),
        },
    },
    # Table II: running time (seconds) for convergence
    "convergence_seconds": {
        "nav-I": {"random": 1049, "pretrained": 683, "prpg": 1136, "proposed": 195},
        "nav-II": {"random": 1135, "pretrained": 1168, "prpg": 1318, "proposed": 571},
        "nav-III": {"random": 3023, "pretrained": 1011, "prpg": 1248, "proposed": 353},
    },
    "convergence_hardware": "Python 3.6, Intel i7-6950X, NVIDIA Titan Xp",
    # adaptation iterations per suite where the paper states them
    "iterations": {
        "nav-I": 100,
        "nav-II": 500,
        "nav-III": 100,
        "reacher-I": 500,
        "reacher-II": 500,
        "reacher-III": 500,
        "reacher-II-wide": 500,
        "reacher-III-wide": 500,
    },
}

# our method name -> the file name the authors' code writes its curve to
# (output/<domain>/<file>.npy; "priw" is their PR+IW, our Proposed)
AUTHORS_METHOD_FILES = {
    "random": "random",
    "pretrained": "pretrained",
    "prpg": "prpg",
    "pr": "pr",
    "iw": "iw",
    "proposed": "priw",
}

# What the authors' code does: the one demo trial per domain stored in their repository
# (HeyuanMingong/irl_cs, commit 21d5b67, output/<domain>/<method>.npy; "priw" is
# Proposed), scored as the tables score a run (the mean return over all iterations). One
# change and one seed each (the change their <domain>.sh script makes), so there is no
# s.e. and the number is not a mean over changes. Their Hopper demo uses the released
# reward (positive returns): it sits under ``hopper-released``, not Table V's ``hopper``.
# Read off their files by benchmarks/authors_curves.py (its summary.csv, in
# benchmarks/results/authors-demo-curves/, is checked against these in the tests).
AUTHORS_DEMO: dict = {
    "source": "the authors' code (HeyuanMingong/irl_cs @ 21d5b67): its stored demo trial, "
    "one change x one seed, mean over all iterations",
    "score": {
        "nav-I": {"random": -58.15, "pretrained": -37.27, "prpg": -60.67, "pr": -37.55,
                  "iw": -29.57, "proposed": -29.43},
        "nav-II": {"random": -60.43, "pretrained": -39.09, "prpg": -60.93, "pr": -35.49,
                   "iw": -29.76, "proposed": -27.70},
        "nav-III": {"random": -77.87, "pretrained": -61.57, "prpg": -72.14, "pr": -61.53,
                    "iw": -46.44, "proposed": -41.20},
        "reacher-I": {"random": -16.37, "pretrained": -15.98, "prpg": -16.44, "proposed": -15.54},
        "reacher-II": {"random": -133.40, "pretrained": -14.41, "prpg": -63.19,
                       "proposed": -8.84},
        "reacher-III": {"random": -73.08, "pretrained": -25.34, "prpg": -59.89,
                        "proposed": -13.32},
        "swimmer": {"random": -59.70, "pretrained": -56.84, "prpg": -59.31, "proposed": -53.03},
        "hopper-released": {"random": 120.25, "pretrained": 142.48, "prpg": 130.87,
                            "proposed": 154.89},
        "halfcheetah": {"random": -58.53, "pretrained": -41.31, "prpg": -59.50,
                        "proposed": -35.52},
    },
}  # fmt: skip

GROUPS: dict[str, dict[str, str]] = {
    "navigation": {"nav-I": "Type I", "nav-II": "Type II", "nav-III": "Type III"},
    "reacher": {
        "reacher-I": "Type I",
        "reacher-II": "Type II",
        "reacher-III": "Type III",
        "reacher-II-wide": "Type II (wide)",
        "reacher-III-wide": "Type III (wide)",
    },
    "locomotion": {
        "swimmer": "Swimmer",
        "hopper": "Hopper",
        "hopper-released": "Hopper (released reward)",
        "halfcheetah": "HalfCheetah",
    },
}

# Suites beyond the paper's: a table shows their columns only where they have data.
OPTIONAL_SUITES = ("reacher-II-wide", "reacher-III-wide", "hopper-released")

METHOD_LABELS = {
    "random": "Random",
    "pretrained": "Pretrained",
    "prpg": "PRPG",
    "proposed": "Proposed",
    "pr": "PR",
    "iw": "IW",
    "rwr1": "RWR-1",
    "rwr2": "RWR-2",
    "rwr3": "RWR-3",
    "proposed-ref": "Proposed (reference code)",
    "pr-ref": "PR (reference code)",
    "iw-ref": "IW (reference code)",
    "proposed-sn": "Proposed (self-normalised)",
    "pr-sn": "PR (self-normalised)",
}
ABLATION_LABELS = {
    "pretrained": "None (= Pretrained)",
    "pr": "PR",
    "iw": "IW",
    "proposed": "PR+IW (= Proposed)",
}
MAIN_METHODS = ("random", "pretrained", "prpg", "proposed")
RWR_METHODS = ("rwr1", "rwr2", "rwr3", "proposed")
ABLATION_METHODS = ("pretrained", "pr", "iw", "proposed")
VARIANT_METHODS = ("proposed", "proposed-ref", "pr", "pr-ref", "iw", "iw-ref")

_COLOURS = {
    "random": "tab:gray",
    "pretrained": "tab:blue",
    "prpg": "tab:green",
    "proposed": "tab:red",
    "pr": "tab:orange",
    "iw": "tab:purple",
    "rwr1": "tab:brown",
    "rwr2": "tab:pink",
    "rwr3": "tab:olive",
}


# The learner profiles of SPEC section 8, in the order the report shows them. Data written
# before profiles existed have no profile column and are read as "modern" (load.py).
PROFILES = ("paper", "public-code", "corrected", "modern")
PROFILE_LABELS = {
    "paper": "paper (as printed)",
    "public-code": "public-code (the authors' code)",
    "corrected": "corrected (unbiased estimator)",
    "modern": "modern (Adam, baseline, normalised actions)",
}
LEGACY_PROFILE = "modern"

# Step-size control variants are named "<method>@lr=<value>"; the base name is the
# method at the profile's own learning rate.
LR_TAG = "@lr="


def colour(method: str) -> str:
    """Matplotlib colour of a method (its reference-code variant shares it)."""
    return _COLOURS.get(base_method(method).removesuffix("-ref").removesuffix("-sn"), "black")


def base_method(method: str) -> str:
    """``"iw@lr=0.05"`` -> ``"iw"``; a base name is returned as is."""
    return method.split(LR_TAG, 1)[0]


def method_lr(method: str) -> float | None:
    """``"iw@lr=0.05"`` -> 0.05; None for a base name (the profile's own lr)."""
    if LR_TAG not in method:
        return None
    return float(method.split(LR_TAG, 1)[1])


def label(method: str, labels: dict[str, str] | None = None) -> str:
    """Display name: ``"IW (lr 0.05)"`` for a step-size variant."""
    labels = {**METHOD_LABELS, **(labels or {})}
    base, lr = base_method(method), method_lr(method)
    text = labels.get(base, base)
    return text if lr is None else f"{text} (lr {lr:g})"


def paper_score(suite: str, method: str) -> tuple[float, float] | None:
    """(mean, s.e.) the paper prints for ``method`` on ``suite``; None when it prints none."""
    return PAPER["score"].get(suite, {}).get(method)


def authors_demo_score(suite: str, method: str) -> float | None:
    """The authors' stored demo trial's score for ``method`` on ``suite`` (one change, one
    seed; :data:`AUTHORS_DEMO`); None where their repository stores none."""
    return AUTHORS_DEMO["score"].get(suite, {}).get(method)
