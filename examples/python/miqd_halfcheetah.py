#!/usr/bin/python3
"""MIQD on halfcheetah-2x3 with the paper's 1000-step episodes, then its archive drawn with
matplotlib: the best return of every cell of the 32 x 32 grid over the two feet's contact
rates, and the QD-score, coverage and max fitness per iteration.

    examples/python/miqd_halfcheetah.py --iterations 300 --threads 2 --out miqd-halfcheetah.png

The run keeps a checkpoint (--checkpoint, every 25 iterations and at the end) and continues
from it when started again with the same settings. Any algorithm of miqd.algorithms() runs
the same way (--algo).
"""
import argparse
import json
import os

import matplotlib

matplotlib.use("Agg")  # files only: no display needed
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import miqd  # noqa: E402


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--algo", default="miqd", choices=[a["name"] for a in miqd.algorithms()])
    parser.add_argument("--task", default="halfcheetah-2x3")
    parser.add_argument("--iterations", type=int, default=300)
    parser.add_argument("--episode-length", type=int, default=1000)
    parser.add_argument("--batch", type=int, default=256)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--threads", type=int, default=os.cpu_count())
    parser.add_argument("--params", default="{}", help="the config's params object (JSON), e.g. "
                        "'{\"miqd\": {\"intrinsic_weight\": 0.3}}'; miqd.default_params() lists every key")
    parser.add_argument("--checkpoint", default="miqd-halfcheetah.ckpt")
    parser.add_argument("--out", default="miqd-halfcheetah.png")
    args = parser.parse_args()

    task = next(t for t in miqd.tasks() if t["name"] == args.task)
    algo = miqd.Algorithm(args.algo, task=args.task, seed=args.seed, batch=args.batch, init_teams=args.batch,
                          episode_length=args.episode_length, threads=args.threads, archive="grid:32x32",
                          params=json.loads(args.params))
    if os.path.exists(args.checkpoint):
        algo.load(args.checkpoint)  # refuses a checkpoint of other settings
        print(f"continuing {args.checkpoint} at iteration {algo.iteration}")
    while algo.iteration < args.iterations:
        row = algo.step()
        if row["iteration"] % 10 == 0 or row["iteration"] == args.iterations:
            print(f"iteration {row['iteration']:4d}  QD-score {row['qd_score']:10.1f}  "
                  f"coverage {row['coverage']:.3f}  max fitness {row['max_fitness']:8.2f}  ({row['seconds']:.1f} s)")
        if row["iteration"] % 25 == 0 or row["iteration"] == args.iterations:
            algo.save(args.checkpoint)

    # The archive as a 32 x 32 image. Grid cells are row-major with the first descriptor most
    # significant (formats.md), so reshape(32, 32)[i, j] is bin i of the first descriptor and
    # bin j of the second; transposed, the first runs along x.
    archive = algo.archive
    image = np.full(32 * 32, np.nan)
    image[archive["cells"]] = archive["fitness"]
    image = image.reshape(32, 32)
    history = algo.history
    iterations = [r["iteration"] for r in history]

    fig, axes = plt.subplots(1, 4, figsize=(18, 4.2), gridspec_kw={"width_ratios": [1.25, 1, 1, 1]})
    lo, hi = task["descriptor_lower"], task["descriptor_upper"]
    shown = axes[0].imshow(image.T, origin="lower", extent=(lo[0], hi[0], lo[1], hi[1]), cmap="viridis",
                           aspect="auto")
    fig.colorbar(shown, ax=axes[0], label="return")
    axes[0].set_xlabel(task["descriptor_names"][0])
    axes[0].set_ylabel(task["descriptor_names"][1])
    axes[0].set_title(f"{args.algo} on {args.task}: {len(archive['cells'])} elites")
    for ax, key, label in zip(axes[1:], ("qd_score", "coverage", "max_fitness"),
                              ("QD-score", "coverage", "max fitness")):
        ax.plot(iterations, [r[key] for r in history])
        ax.set_xlabel("iteration")
        ax.set_title(label)
        ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(args.out, dpi=100)
    print(f"wrote {args.out}: QD-score {algo.metrics['qd_score']:.1f}, coverage {algo.metrics['coverage']:.3f}, "
          f"max fitness {algo.metrics['max_fitness']:.2f}")


if __name__ == "__main__":
    main()
