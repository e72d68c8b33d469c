#!/usr/bin/env python3
"""What limits the appearance novelty tests (docs/training.md, issue 34): the statistics, or the
patches they are fitted on?

Independent of the Rust code on purpose: its own port of the nine appearance statistics (checked
against the ones `terrapn-eval novelty --patches-out` writes beside each patch), scikit-learn's
Gaussian mixture and nearest neighbours. Per camera band (1-3, 3-6, 6-10 m) it prints the AUROC of
trained against untrained surfaces for
  - a 64-component diagonal mixture and a 5-nearest-neighbour distance fitted on each store
    (a 3000-patch draw, as the trainer does);
  - the same two fitted on the first half of the views of the trained surfaces themselves
    ("matched": every distance, no regions mixed in a patch), scored on the other half;
  - a random forest shown the untrained surfaces (cross-validated by view): the ceiling of the
    statistics themselves;
and which trained surfaces the untrained ones' nearest store patches belong to.

    terrapn-eval novelty --weights W --views 48 --patches-out VIEWS
    python3 evaluation/scripts/novelty_limits.py --views VIEWS --store S1.sqlite [--store S2.sqlite]

Needs numpy and scikit-learn (pip install numpy scikit-learn). A store is a trainer store
(`terrapn-trainer import --file F --store S`).
"""
import argparse
import collections
import json
import sqlite3
from pathlib import Path

import numpy as np
from sklearn.ensemble import RandomForestClassifier
from sklearn.metrics import roc_auc_score
from sklearn.mixture import GaussianMixture
from sklearn.model_selection import GroupKFold, cross_val_predict
from sklearn.neighbors import NearestNeighbors

FIT_ITEMS = 3000


def gradient_energy(y):
    """Mean of |dx| + |dy| (forward differences, the last row and column dropped), per image."""
    dx = np.abs(np.diff(y, axis=2))[:, :-1, :]
    dy = np.abs(np.diff(y, axis=1))[:, :, :-1]
    return (dx + dy).mean(axis=(1, 2))


def box_down(y):
    m = y.shape[1] // 2 * 2
    y = y[:, :m, :m]
    return 0.25 * (y[:, 0::2, 0::2] + y[:, 1::2, 0::2] + y[:, 0::2, 1::2] + y[:, 1::2, 1::2])


def statistics(p):
    """The nine appearance statistics of uint8 patches [N, n, n, 3] (costnet/src/appearance.rs)."""
    p = p.astype(np.float64)
    r, g, b = p[..., 0], p[..., 1], p[..., 2]
    s = r + g + b
    y = s / 3.0
    rel = y.mean(axis=(1, 2)) + 1.0
    pr, pg = (r + 1) / (s + 3), (g + 1) / (s + 3)
    half = box_down(y)
    quarter = box_down(half)
    return np.stack(
        [
            (r.sum(axis=(1, 2)) + 1) / (s.sum(axis=(1, 2)) + 3),
            (g.sum(axis=(1, 2)) + 1) / (s.sum(axis=(1, 2)) + 3),
            np.log(rel),
            np.log(y.std(axis=(1, 2)) / rel + 0.005),
            np.log(gradient_energy(y) / rel + 0.002),
            np.log(gradient_energy(half) / rel + 0.002),
            np.log(gradient_energy(quarter) / rel + 0.002),
            np.log(pr.std(axis=(1, 2)) + 0.002),
            np.log(pg.std(axis=(1, 2)) + 0.002),
        ],
        axis=1,
    )


def load_views(folder):
    patches = np.load(Path(folder) / "patches.npy")
    rows = json.loads((Path(folder) / "patches.json").read_text())
    ours = statistics(patches)
    theirs = np.array([row["features"] for row in rows])
    worst = np.abs(ours - theirs).max()
    if worst > 1e-3:
        raise SystemExit(f"this script's statistics differ from terrapn-eval's by {worst:.4f}: fix the port first")
    meta = {k: np.array([row[k] for row in rows]) for k in ("surface", "trained", "band", "view")}
    return ours, meta


def load_store(path):
    rows = sqlite3.connect(path).execute("select patch, patch_size, surface from samples").fetchall()
    n = rows[0][1]
    patches = np.stack([np.frombuffer(r[0], np.uint8).reshape(n, n, 3) for r in rows])
    return statistics(patches), np.array([r[2] for r in rows])


def band_aurocs(score, meta):
    out = []
    for band in range(3):
        m = meta["band"] == band
        out.append(round(roc_auc_score(~meta["trained"][m], score[m]), 3))
    return out


def scores(fit, views, seed=0):
    """Mixture NLL and mean 5-NN distance of `views`, both fitted on `fit` (standardised by it)."""
    mean, std = fit.mean(axis=0), fit.std(axis=0) + 1e-9
    a, b = (fit - mean) / std, (views - mean) / std
    mixture = GaussianMixture(64, covariance_type="diag", reg_covar=1e-3, random_state=seed).fit(a)
    distance = NearestNeighbors(n_neighbors=5).fit(a).kneighbors(b)[0].mean(axis=1)
    return -mixture.score_samples(b), distance


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--views", required=True, help="a folder written by novelty --patches-out")
    parser.add_argument("--store", action="append", default=[], help="a trainer store (repeatable)")
    args = parser.parse_args()
    views, meta = load_views(args.views)
    print(f"{len(views)} views; statistics match terrapn-eval's")

    y = ~meta["trained"]
    ceiling = []
    for band in range(3):
        m = meta["band"] == band
        forest = RandomForestClassifier(300, random_state=0, n_jobs=1)
        p = cross_val_predict(forest, views[m], y[m], groups=meta["view"][m], cv=GroupKFold(4), method="predict_proba")
        ceiling.append(round(roc_auc_score(y[m], p[:, 1]), 3))
    print("ceiling (a forest shown the untrained surfaces), per band:", ceiling)

    half = meta["view"].max() / 2
    fit = meta["trained"] & (meta["view"] < half)
    test = meta["view"] >= half
    nll, distance = scores(views[fit], views)
    sub = {k: v[test] for k, v in meta.items()}
    print("matched fit (the trained surfaces' own views, every distance):",
          "mixture", band_aurocs(nll[test], sub), "neighbours", band_aurocs(distance[test], sub))

    for store in args.store:
        stats, surfaces = load_store(store)
        draw = np.random.default_rng(0).choice(len(stats), min(FIT_ITEMS, len(stats)), replace=False)
        nll, distance = scores(stats[draw], views)
        print(f"{store} ({len(stats)} patches): mixture", band_aurocs(nll, meta), "neighbours", band_aurocs(distance, meta))
        mean, std = stats[draw].mean(axis=0), stats[draw].std(axis=0) + 1e-9
        index = NearestNeighbors(n_neighbors=5).fit((stats[draw] - mean) / std)
        for name in sorted(set(meta["surface"][y])):
            near = index.kneighbors((views[meta["surface"] == name] - mean) / std)[1]
            counts = collections.Counter(surfaces[draw][near].ravel()).most_common(3)
            print(f"    {name}: nearest store patches are", ", ".join(f"{s} {c}" for s, c in counts))


if __name__ == "__main__":
    main()
