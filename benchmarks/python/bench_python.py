#!/usr/bin/python3
"""What calling miqd from Python costs, each figure beside its C++ reference in the same run.

1. GridArchive.add: 600 batches of 256 solutions of 1500 floats into an empty 32x32 grid
   (the pyribs workload bench_archive quotes), against bench_archive's
   BM_GridInsert_600Batches/1500, which inserts the very same numbers from C++ (the stream
   below is the benchmark's: miqd.Rng(1), normals for the solutions, then uniforms).
2. A MAP-Elites iteration driven from Python (ask(), evaluate(), tell()) against step(),
   interleaved, on a MaMuJoCo task.
3. Env.step from Python (with TeamPolicy.act) against Env.rollout's C++ loop, per step
   (eight 1000-step episodes of one team).
4. GridArchive.add against pyribs' GridArchive.add on the same batches, when pyribs is
   installed (it is not a Debian package; the script says so when it is missing).

    PYTHONPATH=build/release/python benchmarks/python/bench_python.py \\
        --bench-archive build/release/benchmarks/bench_archive

Each timing is the median of --repeats runs. Run it on an otherwise idle machine: the
ratios compare like with like, but a neighbour's load widens the spread.
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np

import miqd

BATCH, BATCHES, SOLUTION = 256, 600, 1500


def median_time(fn, repeats):
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def cpp_seconds(args, name):
    """The median real time of bench_archive's benchmark `name` over --repeats repetitions, in seconds."""
    with tempfile.NamedTemporaryFile(suffix=".json") as report:
        subprocess.run([args.bench_archive, f"--benchmark_filter=^{name}$", f"--benchmark_repetitions={args.repeats}",
                        f"--benchmark_out={report.name}", "--benchmark_out_format=json"],
                       capture_output=True, text=True, check=True)
        with open(report.name) as f:
            runs = [b for b in json.load(f)["benchmarks"] if b.get("run_type") == "iteration"]
    scale = {"ns": 1e-9, "us": 1e-6, "ms": 1e-3, "s": 1.0}
    return statistics.median(b["real_time"] * scale[b["time_unit"]] for b in runs)


def insert_stream():
    """bench_archive's Stream(1500, seed 1): one shared solution buffer, per-batch fitness and descriptors."""
    rng = miqd.Rng(1)
    solutions = rng.normal(size=BATCH * SOLUTION).astype(np.float32).reshape(BATCH, SOLUTION)
    fitness = rng.uniform(size=BATCHES * BATCH).reshape(BATCHES, BATCH)
    descriptors = rng.uniform(size=BATCHES * BATCH * 2).astype(np.float32).reshape(BATCHES, BATCH, 2)
    return solutions, fitness, descriptors


def archive_insert(args):
    solutions, fitness, descriptors = insert_stream()
    archive = miqd.GridArchive(cells=[32, 32], ranges=[(0, 1), (0, 1)], solution_dim=SOLUTION)

    def fill():
        archive.clear()
        for b in range(BATCHES):
            archive.add(solutions, fitness[b], descriptors[b])

    fill()  # warm the archive's memory
    python_s = median_time(fill, args.repeats)
    print(f"GridArchive.add from Python: {BATCHES * BATCH / python_s / 1e6:.3f} M inserts/s "
          f"({python_s * 1e3 / BATCHES:.3f} ms per batch of {BATCH})")
    cpp_s = None
    if args.bench_archive and os.path.exists(args.bench_archive):
        cpp_s = cpp_seconds(args, "BM_GridInsert_600Batches/1500")
        print(f"the same inserts from C++ (bench_archive BM_GridInsert_600Batches/1500): "
              f"{BATCHES * BATCH / cpp_s / 1e6:.3f} M inserts/s")
        print(f"  ratio Python / C++ time: {python_s / cpp_s:.3f} (target <= 1.2)")
    else:
        print("  C++ reference skipped: --bench-archive does not name bench_archive")
    all_improve(args)
    try:
        import ribs.archives  # noqa: F401
    except ImportError:
        print("pyribs: not installed here (not a Debian package), so no side-by-side figure; "
              "bench_archive's summary quotes the measurement of pyribs 0.8.3 on this machine kind")
        return python_s, cpp_s
    ribs_archive = ribs.archives.GridArchive(solution_dim=SOLUTION, dims=[32, 32], ranges=[(0, 1), (0, 1)],
                                             dtype=np.float32)

    def fill_ribs():
        ribs_archive.clear()
        for b in range(BATCHES):
            ribs_archive.add(solutions, fitness[b], descriptors[b])

    fill_ribs()
    ribs_s = median_time(fill_ribs, args.repeats)
    print(f"pyribs {ribs.__version__} GridArchive.add (float32): {BATCHES * BATCH / ribs_s / 1e6:.3f} M inserts/s; "
          f"miqd is {ribs_s / python_s:.2f}x faster")
    return python_s, cpp_s


def all_improve(args):
    """Every candidate improves its cell (256 distinct cells per batch, rising fitness), so
    each add copies 256 solutions: bench_archive's BM_GridInsert_AllImprove/1500 workload
    (the cells are another permutation of the grid's; the work is the same)."""
    solutions, _, _ = insert_stream()
    order = np.random.default_rng(3).permutation(1024)
    centres = np.stack([(order // 32 + 0.5) / 32, (order % 32 + 0.5) / 32], axis=1).astype(np.float32)
    archive = miqd.GridArchive(cells=[32, 32], ranges=[(0, 1), (0, 1)], solution_dim=SOLUTION)
    batches = 400
    state = {"b": 0}

    def run():
        for _ in range(batches):
            b = state["b"]
            archive.add(solutions, np.full(BATCH, float(b + 1)), centres[(b % 4) * BATCH:(b % 4 + 1) * BATCH])
            state["b"] = b + 1

    run()
    python_s = median_time(run, args.repeats) / batches
    print(f"GridArchive.add, every candidate improving: {python_s * 1e6:.1f} us per batch from Python")
    if args.bench_archive and os.path.exists(args.bench_archive):
        cpp_s = cpp_seconds(args, "BM_GridInsert_AllImprove/1500")
        print(f"  C++ (bench_archive BM_GridInsert_AllImprove/1500): {cpp_s * 1e6:.1f} us per batch; "
              f"ratio {python_s / cpp_s:.3f}")


def ask_tell_iteration(args):
    kwargs = dict(task=args.task, seed=1, batch=args.batch, init_teams=args.batch,
                  episode_length=args.episode_length, threads=args.threads)
    stepped = miqd.Algorithm("map-elites", **kwargs)
    told = miqd.Algorithm("map-elites", **kwargs)
    stepped.initialise()
    told.initialise()
    step_times, told_times = [], []
    for _ in range(args.iterations):  # interleaved: both see the same machine state
        t0 = time.perf_counter()
        stepped.step()
        step_times.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        told.ask()
        told.tell(told.evaluate())
        told_times.append(time.perf_counter() - t0)
    s, t = statistics.median(step_times), statistics.median(told_times)
    assert np.array_equal(stepped.archive["fitness"], told.archive["fitness"])
    print(f"MAP-Elites iteration on {args.task} (batch {args.batch}, {args.episode_length} steps, "
          f"{args.threads} threads): step() {s * 1e3:.1f} ms, ask/evaluate/tell {t * 1e3:.1f} ms, "
          f"ratio {t / s:.3f} (target <= 1.05)")
    return s, t


def env_step(args):
    """Eight 1000-step episodes of one team, stepped from Python and rolled out in C++ (one
    thread): the rollout's set-up (a copy of the task per call) is spread over 8000 steps."""
    episodes, length = 8, 1000
    env = miqd.make(args.task, episode_length=length)
    team = miqd.Rng(3).normal(0.0, 0.1, size=env.team_size()).astype(np.float32)
    policy = env.policy(team)
    seeds = list(range(11, 11 + episodes))

    def python_episodes():
        steps = 0
        for seed in seeds:
            obs, _ = env.reset(seed=seed)
            done = False
            while not done:
                obs, _, terminations, truncations, _ = env.step(policy.act(obs))
                steps += 1
                done = any(terminations.values()) or any(truncations.values())
        return steps

    steps = python_episodes()
    python_s = median_time(python_episodes, args.repeats)
    teams = np.repeat(team[None, :], episodes, axis=0)
    cpp_s = median_time(lambda: env.rollout(teams, seeds=seeds, threads=1), args.repeats)
    assert int(env.rollout(teams, seeds=seeds, threads=1)["steps"].sum()) == steps
    per_py, per_cpp = python_s / steps * 1e6, cpp_s / steps * 1e6
    print(f"one step on {args.task}: {per_py:.1f} us from Python (reset/act/step), {per_cpp:.1f} us in "
          f"Env.rollout: {per_py - per_cpp:.1f} us of Python overhead per step ({per_py / per_cpp:.2f}x)")
    return per_py, per_cpp


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--bench-archive", default="build/release/benchmarks/bench_archive",
                        help="the bench_archive program of the same build (the C++ insert reference)")
    parser.add_argument("--task", default="halfcheetah-2x3")
    parser.add_argument("--batch", type=int, default=64)
    parser.add_argument("--episode-length", type=int, default=250)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--iterations", type=int, default=7, help="MAP-Elites iterations of each kind")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--only", choices=("archive", "iteration", "env"), help="run one part")
    args = parser.parse_args()
    print(f"miqd {miqd.__version__} (commit {miqd.commit[:7]}), Python {sys.version.split()[0]}, "
          f"numpy {np.__version__}")
    if args.only in (None, "archive"):
        archive_insert(args)
    if args.only in (None, "iteration"):
        ask_tell_iteration(args)
    if args.only in (None, "env"):
        env_step(args)


if __name__ == "__main__":
    main()
