"""The dataset's stats page: counts per stage, vertex-count and area histograms, sample shapes.

    python scripts/dataset_stats.py data/polygons.npz --out docs/dataset
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from hybridnest import dataset  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("npz")
    ap.add_argument("--out", default="docs/dataset")
    ap.add_argument("--samples", type=int, default=48)
    args = ap.parse_args()
    d = dataset.PolygonDataset(args.npz)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    v = d.vertex_counts()

    fig, ax = plt.subplots(1, 2, figsize=(10, 3.5))
    ax[0].hist(v, bins=np.logspace(np.log10(dataset.MIN_VERTICES), np.log10(dataset.MAX_VERTICES), 40))
    ax[0].set(xscale="log", xlabel="vertices", ylabel="polygons", title="vertex count")
    ax[1].hist(d.area_factor, bins=40)
    ax[1].set(xlabel="area factor (unit-area polygon x factor)", title="area after rescaling")
    fig.tight_layout()
    fig.savefig(out / "histograms.png", dpi=90)

    rng = np.random.default_rng(0)
    picks = rng.choice(len(d), args.samples, replace=False)
    cols = 8
    fig, axes = plt.subplots(args.samples // cols, cols, figsize=(12, 1.6 * args.samples // cols))
    for a, k in zip(axes.flat, picks):
        r = d.polygon(int(k))
        a.fill(r[:, 0], r[:, 1], color="#4a7", lw=0.5, ec="k")
        a.set_title(f"{len(r)} v, {dataset.SPLITS[d.split[k]][:5]}", fontsize=7)
        a.set_aspect("equal")
        a.axis("off")
    fig.tight_layout()
    fig.savefig(out / "samples.png", dpi=80)

    st = d.report["stages"]
    rows = [("GSHHS land rings read (all installed resolutions)", st.get("read", 0))]
    rows += [(f"dropped: {k.replace('_', ' ')}", st.get(k, 0)) for k in
             ("invalid", "too_few_vertices", "too_many_vertices", "same_island_coarser", "near_duplicate")]
    rows.append(("kept", st.get("kept", 0)))
    split = [(name, int((d.split == k).sum())) for k, name in enumerate(dataset.SPLITS)]
    res = ", ".join(f"{r}: {n}" for r, n in d.report["per_resolution"].items())
    q = np.percentile(v, [10, 50, 90, 99]).astype(int)
    text = ["# Polygon dataset: stats", "",
            "Built by `hybridnest dataset build --out data/polygons.npz` (rules in `hybridnest/dataset.py`);",
            f"this page by `python scripts/dataset_stats.py {args.npz} --out {args.out}`.", "",
            f"Content checksum (sha256 over the arrays): `{d.checksum}`", "",
            "| stage | rings |", "|---|---:|", *[f"| {a} | {b} |" for a, b in rows], "",
            "Kept per source resolution (f full, h high, i intermediate, l low, c crude): " + res, "",
            "| split | polygons |", "|---|---:|", *[f"| {a} | {b} |" for a, b in split], "",
            f"Vertices: 10th percentile {q[0]}, median {q[1]}, 90th {q[2]}, 99th {q[3]}; "
            + ", ".join(f"{int((v >= k).sum())} with >= {k}" for k in (16, 32, 64)) + ".", "",
            "![histograms](histograms.png)", "", "![samples](samples.png)", ""]
    (out / "README.md").write_text("\n".join(text))
    print(f"wrote {out}/README.md, histograms.png, samples.png")


if __name__ == "__main__":
    main()
