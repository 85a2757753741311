#!/usr/bin/python3
"""miqd's archive on its own: MAP-Elites written in numpy on the planar-arm benchmark of the
QD literature (Cully et al.; QDax and pyribs ship it), inserting into miqd.GridArchive.

A genome holds the joint angles of an arm of `dof` equal links of total length 1, each
angle p_k in [0, 1] standing for 2 pi (p_k - 0.5). The descriptor is the hand's position,
mapped from [-1, 1]^2 to [0, 1]^2; the fitness is minus the variance of the angles (a
smooth arm is best). Every reachable point is reachable, so a good run covers the disc.

    examples/python/arm_map_elites.py --dof 100 --iterations 1000 --out arm.png
"""
import argparse

import numpy as np

import miqd


def arm(genomes):
    """Fitness (n,) and descriptors (n, 2) of genomes (n, dof) in [0, 1]."""
    angles = 2 * np.pi * (genomes - 0.5)
    cumulative = np.cumsum(angles, axis=1)
    link = 1.0 / genomes.shape[1]
    hand = np.stack([link * np.cos(cumulative).sum(axis=1), link * np.sin(cumulative).sum(axis=1)], axis=1)
    return -np.var(angles, axis=1), (hand + 1.0) / 2.0


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--dof", type=int, default=100)
    parser.add_argument("--iterations", type=int, default=1000)
    parser.add_argument("--batch", type=int, default=256)
    parser.add_argument("--sigma", type=float, default=0.05, help="the Gaussian mutation's standard deviation")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", default=None, help="a PNG of the archive (matplotlib)")
    args = parser.parse_args()

    rng = np.random.default_rng(args.seed)
    archive = miqd.GridArchive(cells=[64, 64], ranges=[(0, 1), (0, 1)], solution_dim=args.dof)
    genomes = rng.uniform(0, 1, size=(args.batch, args.dof)).astype(np.float32)
    offset = np.pi ** 2 / 3  # the largest variance of angles in [-pi, pi]: the QD-score's offset
    for i in range(args.iterations + 1):
        fitness, descriptors = arm(genomes.astype(np.float64))
        archive.add(genomes, fitness, descriptors)
        if i % max(1, args.iterations // 10) == 0:
            print(f"iteration {i:5d}: coverage {archive.coverage:.3f}, QD-score {archive.qd_score(offset):9.1f}, "
                  f"best {archive.best()['objective']:.4f}")
        parents = archive.sample_elites(args.batch, seed=int(rng.integers(2**63)))["solutions"]
        genomes = np.clip(parents + args.sigma * rng.standard_normal(parents.shape), 0, 1).astype(np.float32)

    if args.out:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        elites = archive.elites()
        image = np.full(64 * 64, np.nan)
        image[elites["cells"]] = elites["objectives"]
        fig, ax = plt.subplots(figsize=(5.5, 4.5))
        shown = ax.imshow(image.reshape(64, 64).T, origin="lower", extent=(-1, 1, -1, 1), cmap="viridis")
        fig.colorbar(shown, ax=ax, label="- variance of the angles")
        ax.set_xlabel("hand x")
        ax.set_ylabel("hand y")
        ax.set_title(f"planar arm, {args.dof} joints: {len(archive)} elites")
        fig.tight_layout()
        fig.savefig(args.out, dpi=100)
        print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
