#!/usr/bin/env python3
"""A study: every algorithm x task x seed of a named budget as miqd-run runs, and its results.

    miqd_study.py run --budget small --out studies/small [--miqd-run PATH] [--jobs N]
                      [--algos a,b] [--tasks t,u] [--seeds 1,2,3] [--threads K] [--config FILE.json]
    miqd_study.py report --out studies/small      # (re)write the results without running
    miqd_study.py budgets                         # the budgets and what each runs

`run` starts one miqd-run process per run folder (STUDY/runs/TASK/ALGO/seed-S), at most as
many at a time as there are cores (--jobs lowers it), each with --threads 1 unless the
budget or --threads says otherwise. A run whose folder holds the completion marker
(study-done.json, written after miqd-run exits 0 with its last metrics.csv row at the
budget's final iteration) is skipped; a folder with run files but no marker is continued
with --resume; the others start afresh. One progress line on stderr counts the runs done,
running and left, with an ETA from the wall times of finished runs. A run that exits
nonzero is reported with the tail of its output (STUDY/runs/.../study-run.log, kept), the
others go on, and the study exits 1 at the end. Ctrl-C or SIGTERM stops the running runs
(each checkpoints) and exits 130 / 143; the next `run` continues them.

Written into STUDY: study.json (the plan: budget, flags, runs), results.csv (one row per
run), summary.md (per task and algorithm, mean and standard deviation over seeds at 25%,
50%, 75% and 100% of the budget, ranked by final QD-score) and, with matplotlib,
curves-TASK.png, ablations-TASK.png and archives-TASK.png (docs/pages/study.md).
Python 3 standard library for running and the tables; numpy and matplotlib (Debian:
python3-numpy python3-matplotlib) for the figures.
"""
import argparse
import csv
import importlib.util
import json
import math
import os
import shutil
import signal
import statistics
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ALGORITHMS = ("map-elites", "pga-me", "qd-pg", "dcg-me", "dcrl-me", "miqd",
              "miqd-episode-descriptor", "miqd-no-mi", "miqd-random-policies")
# MIQD's ablations, each against miqd as in the paper's Figures 3, 5 and 6.
ABLATIONS = (("miqd-episode-descriptor", "episode descriptor instead of fragments (Figure 3)"),
             ("miqd-no-mi", "no mutual-information reward (Figure 5)"),
             ("miqd-random-policies", "random instead of neighbouring target policies (Figure 6)"))
# Seconds per iteration of each algorithm on halfcheetah-2x3 at the small budget's flags,
# one thread (docs/pages/study.md): only the order in which runs start, the slowest first,
# so that the last to finish is a short one.
SECONDS_PER_ITERATION = {"map-elites": 0.07, "pga-me": 1.4, "qd-pg": 2.7, "dcg-me": 5.0, "dcrl-me": 5.0, "miqd": 2.5,
                         "miqd-episode-descriptor": 2.5, "miqd-no-mi": 1.8, "miqd-random-policies": 2.6}
METRICS = (("qd_score", "QD-score"), ("coverage", "coverage"), ("max_fitness", "max fitness"))
FRACTIONS = (0.25, 0.5, 0.75, 1.0)
MARKER = "study-done.json"
LOG = "study-run.log"
RUN_FILES = ("config.json", "metrics.csv", "checkpoint.bin", "checkpoint.bin.prev", "archive", "archives")
LOCK = "study.lock"

# The critics and MINE of the gradient-based algorithms made tiny, so that a smoke run
# takes a fraction of a second: the smoke budget checks the machinery, not the algorithms.
_TINY_PG = {"steps": 5, "batch_size": 32}
_TINY_CRITIC = {"critic_steps": 10, "batch_size": 32, "critic": {"hidden_sizes": [32, 32]}, "policy_gradient": _TINY_PG}
SMOKE_PARAMS = {
    "pg": dict(_TINY_CRITIC),
    "dcg": dict(_TINY_CRITIC),
    "dcrl": dict(_TINY_CRITIC),
    "miqd": {"critic_steps": 10, "batch_size": 32, "policy_gradient": _TINY_PG,
             "critic": {"hidden_sizes": [32, 32]}, "mine": {"hidden": [32, 32]}},
}

# Every algorithm of a budget gets the same flags, hence the same evaluations
# (init-teams + iterations x batch) and the same environment-step budget
# (evaluations x episode-length). docs/pages/study.md gives the arithmetic of `small`.
BUDGETS = {
    "smoke": {
        "description": "Seconds, for CI: the machinery end to end, tiny episodes and critics",
        "tasks": ["coop-point", "halfcheetah-2x3"],
        "seeds": [1, 2],
        "flags": {"iterations": 2, "batch": 4, "init-teams": 8, "episode-length": 20,
                  "archive": "auto", "checkpoint-every": 0, "threads": 1},
        # HalfCheetah's shortest sensible episode is longer than coop-point's.
        "task_flags": {"halfcheetah-2x3": {"episode-length": 50}},
        "params": SMOKE_PARAMS,
    },
    "small": {
        "description": "About 70 minutes on 2 cores with 2 jobs (docs/pages/study.md)",
        "tasks": ["halfcheetah-2x3", "walker2d-2x3"],
        "seeds": [1, 2, 3],
        "flags": {"iterations": 100, "batch": 8, "init-teams": 64, "episode-length": 250,
                  "archive": "auto", "checkpoint-every": 10, "threads": 1},
    },
    "long": {
        "description": "The paper's 1000-step episodes and 8 teams, 300 iterations, 3 seeds, two tasks: "
                       "about 4 hours on 2 cores (docs/pages/study.md)",
        "tasks": ["halfcheetah-2x3", "walker2d-2x3"],
        "seeds": [1, 2, 3],
        "flags": {"iterations": 300, "batch": 8, "init-teams": 64, "episode-length": 1000,
                  "archive": "auto", "checkpoint-every": 10, "threads": 1},
    },
    "paper": {
        "description": "The paper's four robots, 8 teams per iteration, 1000-step episodes, 5 seeds: "
                       "for a machine with many cores",
        "tasks": ["halfcheetah-2x3", "ant-4x2", "walker2d-2x3", "humanoid-9x8"],
        "seeds": [1, 2, 3, 4, 5],
        "flags": {"iterations": 2000, "batch": 8, "init-teams": 128, "episode-length": 1000,
                  "archive": "auto", "checkpoint-every": 50, "threads": 1},
    },
}


class StudyError(Exception):
    pass


# ---------------------------------------------------------------------------- the plan

def csv_list(text, cast=str):
    """A comma-separated list, each item once, in order."""
    try:
        return list(dict.fromkeys(cast(x.strip()) for x in text.split(",") if x.strip()))
    except ValueError:
        raise StudyError(f"'{text}': expected comma-separated {'integers' if cast is int else 'names'}")


def deep_merge(base, over):
    out = dict(base)
    for k, v in over.items():
        out[k] = deep_merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out


def run_folder(task, algo, seed):
    return os.path.join("runs", task, algo, f"seed-{seed}")


def make_plan(args):
    budget = BUDGETS[args.budget]
    algos = csv_list(args.algos) if args.algos else list(ALGORITHMS)
    tasks = csv_list(args.tasks) if args.tasks else list(budget["tasks"])
    seeds = csv_list(args.seeds, int) if args.seeds else list(budget["seeds"])
    unknown = [a for a in algos if a not in ALGORITHMS]
    if unknown:
        raise StudyError(f"unknown algorithm(s) {', '.join(unknown)}; accepted: {', '.join(ALGORITHMS)}")
    if not algos or not tasks or not seeds:
        raise StudyError("--algos, --tasks and --seeds must each name at least one")
    config = {"params": budget["params"]} if budget.get("params") else {}
    if args.config:
        try:
            with open(args.config) as f:
                given = json.load(f)
            if not isinstance(given, dict):
                raise ValueError("must hold a JSON object")
            config = deep_merge(config, given)
        except (OSError, ValueError) as e:
            raise StudyError(f"--config {args.config}: {e}")
    runs = []
    for task in tasks:
        flags = dict(budget["flags"], **budget.get("task_flags", {}).get(task, {}))
        if args.threads:
            flags["threads"] = args.threads
        evaluations = flags["init-teams"] + flags["iterations"] * flags["batch"]
        for algo in algos:
            for seed in seeds:
                runs.append({"task": task, "algo": algo, "seed": seed, "folder": run_folder(task, algo, seed),
                             "flags": flags, "evaluations": evaluations,
                             "env_steps": evaluations * flags["episode-length"]})
    return {"budget": args.budget, "description": budget["description"], "config": config, "runs": runs}


def load_plan(out):
    path = os.path.join(out, "study.json")
    try:
        with open(path) as f:
            plan = json.load(f)
    except FileNotFoundError:
        return None
    except ValueError as e:
        raise StudyError(f"{path} is not valid JSON ({e})")
    check_plan(plan, path)
    return plan


def check_plan(plan, path):
    """study.json as make_plan() writes it, or a StudyError naming what is not."""
    def bad(what):
        raise StudyError(f"{path}: {what}; it is not a study plan written by miqd_study.py (move it away, "
                         "or use another --out)")
    if not isinstance(plan, dict):
        bad(f"holds a JSON {type(plan).__name__}, not an object")
    for key, kind in (("budget", str), ("config", dict), ("runs", list)):
        if not isinstance(plan.get(key), kind):
            bad(f"key '{key}' is missing or not a{'n object' if kind is dict else ' ' + kind.__name__}")
    for i, r in enumerate(plan["runs"]):
        if not isinstance(r, dict):
            bad(f"runs[{i}] is not an object")
        for key, kind in (("task", str), ("algo", str), ("seed", int), ("folder", str), ("flags", dict)):
            if not isinstance(r.get(key), kind) or isinstance(r.get(key), bool):
                bad(f"runs[{i}]['{key}'] is missing or not a{'n object' if kind is dict else ' ' + kind.__name__}")
        if not isinstance(r["flags"].get("iterations"), int):
            bad(f"runs[{i}]['flags']['iterations'] is missing or not an integer")
        if os.path.isabs(r["folder"]) or ".." in r["folder"].split(os.sep):
            bad(f"runs[{i}]['folder'] '{r['folder']}' is not a folder inside the study")


class StudyLock:
    """The study folder held by one `miqd_study.py run` at a time (flock on STUDY/study.lock,
    dropped by the kernel however the holder ends); a second one is refused, naming the
    holder's pid, before it writes anything."""

    def __init__(self, study):
        import fcntl
        self.path = os.path.join(study, LOCK)
        self.fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(self.fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.pread(self.fd, 32, 0).decode(errors="replace").strip() or "unknown"
            os.close(self.fd)
            raise StudyError(f"{study} is in use by another miqd_study.py run (pid {holder}, holding {self.path}); "
                             "wait for it to finish or use another --out")
        os.ftruncate(self.fd, 0)
        os.pwrite(self.fd, f"{os.getpid()}\n".encode(), 0)

    def close(self):
        os.close(self.fd)


def merge_plans(old, new):
    """The runs of an earlier `run` in the same folder stay in the plan (and the report)."""
    if old is None:
        return new
    if old.get("budget") != new["budget"] or old.get("config") != new["config"]:
        raise StudyError(f"the study folder holds budget '{old.get('budget')}' with its own config; "
                         "use another --out for another budget or config")
    seen = {r["folder"]: r for r in old.get("runs", [])}
    for r in new["runs"]:
        if r["folder"] in seen and seen[r["folder"]]["flags"] != r["flags"]:
            raise StudyError(f"{r['folder']} was planned with other flags ({seen[r['folder']]['flags']}); "
                             "use another --out")
        seen[r["folder"]] = r
    return dict(new, runs=list(seen.values()))


def write_atomic(path, text):
    tmp = f"{path}.tmp{os.getpid()}"
    with open(tmp, "w") as f:
        f.write(text)
    os.replace(tmp, path)


# ---------------------------------------------------------------------------- one run's files

def read_rows(folder):
    """metrics.csv as a list of dicts of floats (empty when missing)."""
    try:
        with open(os.path.join(folder, "metrics.csv"), newline="") as f:
            rows = []
            for r in csv.DictReader(f):
                try:
                    rows.append({k: float(v) for k, v in r.items() if k is not None and v not in (None, "")})
                except ValueError:
                    break  # a line cut short by a kill: the rows before it stand
            return [r for r in rows if "iteration" in r and "seconds" in r]
    except FileNotFoundError:
        return []


def completion(study, run):
    """The run's completion marker when the run is complete (None otherwise): written for
    these flags, and metrics.csv ends at the final iteration."""
    folder = os.path.join(study, run["folder"])
    try:
        with open(os.path.join(folder, MARKER)) as f:
            marker = json.load(f)
    except (OSError, ValueError):
        return None
    rows = read_rows(folder)
    last = int(rows[-1]["iteration"]) if rows else -1
    return marker if marker.get("flags") == run["flags"] and last == run["flags"]["iterations"] else None


def is_complete(study, run):
    return completion(study, run) is not None


def miqd_run_command(study, run, miqd_run, config_file, resume, pictures="none"):
    flags = run["flags"]
    cmd = [miqd_run, "--task", run["task"], "--algo", run["algo"], "--seed", str(run["seed"])]
    for key in ("iterations", "batch", "init-teams", "episode-length", "threads", "archive", "checkpoint-every"):
        cmd += [f"--{key}", str(flags[key])]
    cmd += ["--pictures", pictures]
    if config_file:
        cmd += ["--config", config_file]
    cmd += ["--out", os.path.join(study, run["folder"])]
    return cmd + (["--resume"] if resume else [])


def log_tail(path, lines=15):
    try:
        with open(path, errors="replace") as f:
            text = f.read()[-20000:]
    except OSError:
        return "(no output)"
    # Progress bars rewrite their line with \r: keep the last state of each line.
    kept = [ln.split("\r")[-1] for ln in text.split("\n")]
    kept = [ln for ln in kept if ln.strip()]
    return "\n".join(kept[-lines:]) or "(no output)"


# ---------------------------------------------------------------------------- running

def duration(seconds):
    seconds = int(round(seconds))
    h, rest = divmod(seconds, 3600)
    return f"{h}:{rest // 60:02d}:{rest % 60:02d}" if h else f"{rest // 60}:{rest % 60:02d}"


class Progress:
    """One line on stderr: rewritten in place on a terminal, a new line per change elsewhere."""

    def __init__(self):
        self.tty, self.last, self.key = sys.stderr.isatty(), None, None

    def show(self, text, key=None, final=False):
        """key: what must change for a new line when stderr is not a terminal."""
        if self.tty:
            sys.stderr.write("\r" + text.ljust(len(self.last or "")) + ("\n" if final else ""))
            sys.stderr.flush()
        elif key != self.key or final:
            sys.stderr.write(text + "\n")
        self.last, self.key = text, key

    def clear(self):
        """Before other output: a terminal's progress line is blanked."""
        if self.tty and self.last:
            sys.stderr.write("\r" + " " * len(self.last) + "\r")
            self.last = None


def estimate(run, finished):
    """Expected wall seconds of a run: the mean of finished runs of its algorithm and task,
    else of its algorithm, else of all finished runs; None before any has finished."""
    for same in (lambda r: (r["algo"], r["task"]) == (run["algo"], run["task"]),
                 lambda r: r["algo"] == run["algo"], lambda r: True):
        walls = [w for r, w in finished if same(r)]
        if walls:
            return statistics.fmean(walls)
    return None


def run_study(args):
    plan = make_plan(args)
    wanted = {r["folder"] for r in plan["runs"]}
    jobs_max = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    threads = max(r["flags"]["threads"] for r in plan["runs"])
    jobs = max(1, min(args.jobs or jobs_max, jobs_max // threads if threads <= jobs_max else 1))
    miqd_run = args.miqd_run or os.environ.get("MIQD_RUN") or os.path.join(
        HERE, "..", "build", "release", "examples", "miqd-run")
    if os.sep not in miqd_run:
        miqd_run = shutil.which(miqd_run) or miqd_run
    if not (os.path.isfile(miqd_run) and os.access(miqd_run, os.X_OK)):
        raise StudyError(f"no miqd-run at {miqd_run}; build it (cmake --build build/release --target miqd-run) "
                         "or give --miqd-run PATH")
    miqd_run = os.path.abspath(miqd_run)
    study = os.path.abspath(args.out)
    os.makedirs(study, exist_ok=True)
    lock = StudyLock(study)
    try:
        return run_locked(args, plan, wanted, jobs, miqd_run, study)
    finally:
        lock.close()


def run_locked(args, plan, wanted, jobs, miqd_run, study):
    plan = merge_plans(load_plan(study), plan)
    plan["miqd_run"] = miqd_run
    config_file = None
    if plan["config"]:
        config_file = os.path.join(study, "miqd-run-config.json")
        write_atomic(config_file, json.dumps(plan["config"], indent=1, sort_keys=True) + "\n")
    write_atomic(os.path.join(study, "study.json"), json.dumps(plan, indent=1) + "\n")

    todo, finished, skipped = [], [], 0
    for run in plan["runs"]:
        if run["folder"] not in wanted:
            continue
        marker = completion(study, run)
        if marker is not None:
            skipped += 1
            finished.append((run, max(marker.get("session_seconds", 0), marker.get("run_seconds", 0))))
        else:
            todo.append(run)
    total = skipped + len(todo)
    # The children draw no pictures of their own (the study draws its figures) unless asked.
    pictures = "every" if args.run_pictures else "none"
    env = dict(os.environ)
    stop = {"signal": 0, "forwarded": False}

    def on_signal(sig, _frame):
        stop["signal"] = sig

    old_handlers = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    progress = Progress()
    running, failed, resumed, started_at = {}, [], 0, time.monotonic()
    queue = sorted(todo, key=lambda r: -SECONDS_PER_ITERATION.get(r["algo"], 1.0))
    print(f"miqd_study: {total} runs of budget '{plan['budget']}' in {study}: {skipped} already complete, "
          f"{len(todo)} to run, {jobs} at a time", file=sys.stderr)
    def start(run):
        folder = os.path.join(study, run["folder"])
        os.makedirs(folder, exist_ok=True)
        resume = any(os.path.exists(os.path.join(folder, f)) for f in RUN_FILES)
        try:
            os.unlink(os.path.join(folder, MARKER))
        except FileNotFoundError:
            pass
        cmd = miqd_run_command(study, run, miqd_run, config_file, resume, pictures)
        # Appended: the output of every session of the run stays, the first one's included.
        log = open(os.path.join(folder, LOG), "a")
        log.write("$ " + " ".join(cmd) + "\n")
        log.flush()
        # Its own session: a Ctrl-C reaches the study only, which stops the runs (below).
        proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, env=env,
                                stdin=subprocess.DEVNULL, start_new_session=True)
        running[proc.pid] = (proc, run, log, time.monotonic(), resume)
        return resume

    def reap(pid):
        proc, run, log, t0, resume = running.pop(pid)
        log.close()
        wall = time.monotonic() - t0
        folder = os.path.join(study, run["folder"])
        rows = read_rows(folder)
        last = int(rows[-1]["iteration"]) if rows else -1
        if proc.returncode == 0 and last == run["flags"]["iterations"]:
            write_atomic(os.path.join(folder, MARKER), json.dumps(
                {"flags": run["flags"], "session_seconds": round(wall, 3), "run_seconds": rows[-1]["seconds"],
                 "resumed": resume, "finished": time.strftime("%Y-%m-%dT%H:%M:%S")}, indent=1) + "\n")
            finished.append((run, max(wall, rows[-1]["seconds"])))
        # A run stopped by the study's signal exits 130 / 143 once checkpointed, or dies by
        # the signal itself when it arrived before miqd-run set its handlers (its first
        # milliseconds): neither is a failure, and the next `run` continues it.
        elif not (stop["signal"] and proc.returncode in (130, 143, -signal.SIGINT, -signal.SIGTERM)):
            why = (f"exit status {proc.returncode}" if proc.returncode != 0 else
                   f"exit status 0 but metrics.csv ends at iteration {last}")
            failed.append(run)
            progress.clear()
            print(f"miqd_study: FAILED {run['folder']} ({why}); its folder is kept, output tail "
                  f"({os.path.join(folder, LOG)}):\n{log_tail(os.path.join(folder, LOG))}\n", file=sys.stderr)

    try:
        while queue or running:
            for pid in [pid for pid, (proc, *_) in running.items() if proc.poll() is not None]:
                reap(pid)
            while queue and len(running) < jobs and not stop["signal"]:
                resumed += start(queue.pop(0))
            if stop["signal"] and not stop["forwarded"]:
                stop["forwarded"] = True
                queue.clear()
                for proc, *_ in running.values():
                    proc.send_signal(signal.SIGTERM)  # miqd-run ends its iteration and checkpoints
            now = time.monotonic()
            done = len(finished)
            eta = "--"
            if done:
                left = sum(estimate(r, finished) for r in queue)
                left += sum(max(estimate(r, finished) - (now - t0), 0) for _, r, _, t0, _ in running.values())
                eta = duration(left / jobs)
            progress.show(f"miqd_study: {done}/{total} done, {len(running)} running, {len(failed)} failed, "
                          f"elapsed {duration(now - started_at)}, ETA {eta}", key=(done, len(running), len(failed)))
            if running:
                time.sleep(0.2)
    finally:
        for s, h in old_handlers.items():
            signal.signal(s, h)
    if progress.tty and progress.last:
        progress.show(progress.last, final=True)
    print(f"miqd_study: {len(finished) - skipped} ran, {resumed} of them resumed, {skipped} skipped (complete), "
          f"{len(failed)} failed", file=sys.stderr)
    write_report(study, plan)
    if stop["signal"]:
        print(f"miqd_study: stopped by signal {stop['signal']}; the same command continues", file=sys.stderr)
        return 128 + stop["signal"]
    if failed:
        print("miqd_study: failed runs: " + ", ".join(r["folder"] for r in failed), file=sys.stderr)
        return 1
    return 0


# ---------------------------------------------------------------------------- the report

def fraction_iteration(q, iterations):
    """The iteration at fraction q of the budget, rounded half up."""
    return math.floor(q * iterations + 0.5)


def at_fraction(rows, iterations, q):
    """The row at fraction q of the budget (or the last before it)."""
    target = fraction_iteration(q, iterations)
    best = None
    for r in rows:
        if r["iteration"] <= target:
            best = r
    return best


def mean_sd(values):
    values = [v for v in values if math.isfinite(v)]
    if not values:
        return float("nan"), float("nan")
    return statistics.fmean(values), (statistics.stdev(values) if len(values) > 1 else float("nan"))


def fmt(x, digits=4):
    if not math.isfinite(x):
        return "n/a"
    return f"{x:.{digits}g}" if abs(x) < 10 ** digits else f"{x:.0f}"


def fmt_ms(m, s):
    return fmt(m) + ("" if not math.isfinite(s) else f" ± {fmt(s, 2)}")


def collect(study, plan):
    """Per run: its plan entry, metrics rows and whether it is complete."""
    out = []
    for run in plan["runs"]:
        folder = os.path.join(study, run["folder"])
        rows = read_rows(folder)
        if rows:
            out.append({"run": run, "rows": rows, "complete": is_complete(study, run), "folder": folder})
    return out


def write_results_csv(study, results):
    columns = ["task", "algorithm", "seed", "iterations", "evaluations", "env_steps",
               "qd_score", "coverage", "max_fitness", "wall_seconds", "complete"]
    tmp = os.path.join(study, f"results.csv.tmp{os.getpid()}")
    with open(tmp, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(columns)
        for r in results:
            last, flags = r["rows"][-1], r["run"]["flags"]
            evaluations = int(last.get("evaluations", r["run"]["evaluations"]))
            w.writerow([r["run"]["task"], r["run"]["algo"], r["run"]["seed"], int(last["iteration"]),
                        evaluations, evaluations * flags["episode-length"],
                        repr(last["qd_score"]), repr(last["coverage"]), repr(last["max_fitness"]),
                        repr(last["seconds"]), int(r["complete"])])
    os.replace(tmp, os.path.join(study, "results.csv"))


def by_task_algo(results):
    groups = {}
    for r in results:
        if r["complete"]:
            groups.setdefault(r["run"]["task"], {}).setdefault(r["run"]["algo"], []).append(r)
    return groups


def ordered_algos(algos):
    return [a for a in ALGORITHMS if a in algos]


def write_summary(study, plan, results):
    groups = by_task_algo(results)
    lines = [f"# Study: budget `{plan['budget']}`", "", plan["description"] + ".", "",
             "Mean ± standard deviation over seeds (complete runs only); rank 1 has the highest mean "
             "final QD-score. Every algorithm of a task has the same budget: evaluations = init-teams + "
             "iterations x batch, environment steps = evaluations x episode-length (an upper bound: "
             "an episode that terminates early uses fewer).", ""]
    for task in dict.fromkeys(r["task"] for r in plan["runs"]):
        algos = groups.get(task, {})
        lines += [f"## {task}", ""]
        if not algos:
            lines += ["No complete run yet.", ""]
            continue
        flags = next(iter(algos.values()))[0]["run"]["flags"]
        lines += ["Flags: " + ", ".join(f"`--{k} {v}`" for k, v in flags.items()) + ".", ""]
        final = {a: {k: mean_sd([r["rows"][-1][k] for r in rs]) for k, _ in METRICS} for a, rs in algos.items()}
        ranking = sorted(algos, key=lambda a: -final[a]["qd_score"][0] if math.isfinite(final[a]["qd_score"][0])
                         else math.inf)
        lines += ["| rank | algorithm | seeds | evaluations | env steps | QD-score | coverage | max fitness "
                  "| wall s / run |", "|---|---|---|---|---|---|---|---|---|"]
        for rank, a in enumerate(ranking, 1):
            rs = algos[a]
            ev = int(rs[0]["rows"][-1].get("evaluations", rs[0]["run"]["evaluations"]))
            wall = statistics.fmean(r["rows"][-1]["seconds"] for r in rs)
            lines.append(f"| {rank} | {a} | {len(rs)} | {ev} | {ev * flags['episode-length']} | "
                         + " | ".join(fmt_ms(*final[a][k]) for k, _ in METRICS) + f" | {fmt(wall, 3)} |")
        lines.append("")
        for key, name in METRICS:
            lines += [f"{name} over the budget ({task}):", "",
                      "| algorithm | " + " | ".join(f"{int(q * 100)}% (iteration {fraction_iteration(q, flags['iterations'])})"
                                                   for q in FRACTIONS) + " |",
                      "|---|" + "---|" * len(FRACTIONS)]
            for a in ordered_algos(algos):
                cells = []
                for q in FRACTIONS:
                    vals = [at_fraction(r["rows"], r["run"]["flags"]["iterations"], q) for r in algos[a]]
                    cells.append(fmt_ms(*mean_sd([v[key] for v in vals if v is not None])))
                lines.append(f"| {a} | " + " | ".join(cells) + " |")
            lines.append("")
        lines += emitter_table(task, algos)
        lines += phase_table(task, algos)
    pending = [r for r in plan["runs"] if not any(x["run"]["folder"] == r["folder"] and x["complete"] for x in results)]
    if pending:
        lines += ["## Not complete", "", "Left out above (missing, failed or still running): "
                  + ", ".join(f"`{r['folder']}`" for r in pending) + ".", ""]
    write_atomic(os.path.join(study, "summary.md"), "\n".join(lines))


def emitter_table(task, algos):
    """How often each emitter's offspring entered the archive: per algorithm and emitter K
    (metrics.csv's emitterK_* columns, bundle order), the offspring over the whole run and
    the percentage that filled a new cell or improved one, mean ± sd over seeds."""
    lines = [f"Offspring per emitter ({task}; emitters in the algorithm's bundle order, see "
             "docs/pages/algorithms.md): total over the run, and the share that was added to an "
             "empty cell or improved an elite:", "",
             "| algorithm | emitter | offspring | added % | improved % |", "|---|---|---|---|---|"]
    for a in ordered_algos(algos):
        rs = algos[a]
        k = 0
        while f"emitter{k}_offspring" in rs[0]["rows"][-1]:
            def total(r, what):
                return sum(row.get(f"emitter{k}_{what}", 0.0) for row in r["rows"][1:])
            offspring = [total(r, "offspring") for r in rs]
            added = [100.0 * total(r, "added") / o if o else math.nan for r, o in zip(rs, offspring)]
            improved = [100.0 * total(r, "improved") / o if o else math.nan for r, o in zip(rs, offspring)]
            lines.append(f"| {a} | {k} | {int(statistics.fmean(offspring))} | {fmt_ms(*mean_sd(added))} | "
                         f"{fmt_ms(*mean_sd(improved))} |")
            k += 1
    return lines + [""]


def phase_table(task, algos):
    """Where the runs' time went: per algorithm, the mean seconds per iteration of each
    phase (metrics.csv's time_* columns, iterations 1 on), over seeds; phases no algorithm
    spends time in are left out. Runs written before these columns existed have none."""
    names = []
    for a in ordered_algos(algos):
        for key in algos[a][0]["rows"][-1]:
            if key.startswith("time_") and key not in names:
                names.append(key)
    per_iteration = {}
    for a in ordered_algos(algos):
        rows = [row for r in algos[a] for row in r["rows"][1:]]
        if rows and all(n in rows[0] for n in names):
            per_iteration[a] = {n: statistics.fmean(row[n] for row in rows) for n in names}
    if not per_iteration:
        return []
    used = [n for n in names if any(v[n] > 0 for v in per_iteration.values())]
    lines = [f"Seconds per iteration in each phase ({task}; metrics.csv's time_* columns, the mean "
             "over iterations and seeds; MINE's step runs beside the critic's heads, so `intrinsic` "
             "may overlap `critic`):", "",
             "| algorithm | " + " | ".join(n[len("time_"):] for n in used) + " |",
             "|---|" + "---|" * len(used)]
    for a, v in per_iteration.items():
        lines.append(f"| {a} | " + " | ".join(fmt(v[n], 3) for n in used) + " |")
    return lines + [""]


def write_figures(study, plan, results):
    """The figures; returns the files written, or None without matplotlib."""
    if any(importlib.util.find_spec(m) is None for m in ("numpy", "matplotlib")):
        return None
    sys.path.insert(0, HERE)
    sys.dont_write_bytecode = True  # no __pycache__ in scripts/
    try:
        import miqd_plot  # the pictures of one run: its archive drawing is reused here
    finally:
        sys.path.pop(0)
    import numpy as np
    plt = miqd_plot.plt
    written = []
    groups = by_task_algo(results)
    for task, algos in sorted(groups.items()):
        fig, axes = plt.subplots(1, 3, figsize=(14, 4))
        draw_metrics(np, axes, [(algos[a], a, {"lw": 2.2 if a == "miqd" else 1.3}) for a in ordered_algos(algos)])
        fig.suptitle(f"{task}: mean ± sd over seeds")
        fig.tight_layout()
        written.append(save(miqd_plot, fig, os.path.join(study, f"curves-{task}.png")))

        present = [(a, why) for a, why in ABLATIONS if a in algos]
        if "miqd" in algos and present:
            fig, axes = plt.subplots(len(present), 3, figsize=(14, 3.6 * len(present)), squeeze=False)
            for row, (a, why) in zip(axes, present):
                draw_metrics(np, row, [(algos["miqd"], "miqd", {"color": "C0"}), (algos[a], a, {"color": "C3"})],
                             f": {why}")
            fig.suptitle(f"{task}: MIQD against its ablations")
            fig.tight_layout()
            written.append(save(miqd_plot, fig, os.path.join(study, f"ablations-{task}.png")))

        picture = archives_figure(miqd_plot, np, task, algos)
        if picture is not None:
            written.append(save(miqd_plot, picture, os.path.join(study, f"archives-{task}.png")))

        picture = mine_figure(plt, np, task, algos)
        if picture is not None:
            written.append(save(miqd_plot, picture, os.path.join(study, f"mine-{task}.png")))
    return written


def learning_key(rs, suffix):
    """The metrics.csv column `emitterK_<suffix>` that holds finite values in the runs
    `rs` (the gradient emitter's), or None (e.g. a miqd-run without these columns)."""
    for key in rs[0]["rows"][-1]:
        if key.startswith("emitter") and key.endswith("_" + suffix):
            if any(math.isfinite(row.get(key, math.nan)) for r in rs for row in r["rows"][1:]):
                return key
    return None


def mine_figure(plt, np, task, algos):
    """The paper's claim that fragments lower the discriminator's loss: MINE's loss (minus
    its estimate of I(s, u; fd)) and the critic's TD loss against iterations, MIQD (fragment
    descriptors) against its full-episode ablation; None without both or their columns."""
    pair = [a for a in ("miqd", "miqd-episode-descriptor") if a in algos]
    if len(pair) < 2:
        return None
    keys = {a: (learning_key(algos[a], "intrinsic"), learning_key(algos[a], "critic_loss")) for a in pair}
    if any(k is None for ks in keys.values() for k in ks):
        return None
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8))
    for a, color in zip(pair, ("C0", "C3")):
        mi_key, loss_key = keys[a]
        rs = [{"rows": [dict(row, mine_loss=-row[mi_key]) for row in r["rows"][1:]]} for r in algos[a]]
        draw_band(np, axes[0], rs, "mine_loss", a, color=color)
        rs = [{"rows": r["rows"][1:]} for r in algos[a]]
        draw_band(np, axes[1], rs, loss_key, a, color=color)
    for ax, title in zip(axes, ("MINE loss (minus the estimate of I, nats)", "critic TD loss")):
        ax.set_title(title)
        ax.set_xlabel("iteration")
        ax.grid(alpha=0.3)
    axes[1].set_yscale("log")
    axes[0].legend(fontsize=8)
    fig.suptitle(f"{task}: fragments against full-episode descriptors")
    fig.tight_layout()
    return fig


def draw_band(np, ax, rs, key, label, **style):
    """The mean over the runs `rs` of one metric against iterations, a band of ± one sd."""
    n = min(len(r["rows"]) for r in rs)
    x = np.array([row["iteration"] for row in rs[0]["rows"][:n]])
    y = np.array([[row[key] for row in r["rows"][:n]] for r in rs])
    y = np.where(np.isfinite(y), y, np.nan)
    mean = np.nanmean(y, axis=0)
    line, = ax.plot(x, mean, label=f"{label} ({len(rs)} seeds)" if len(rs) > 1 else label, **style)
    if len(rs) > 1:
        sd = np.nanstd(y, axis=0, ddof=1)
        ax.fill_between(x, mean - sd, mean + sd, alpha=0.2, color=line.get_color())


def draw_metrics(np, axes, series, suffix=""):
    """One axis per metric, each with every (runs, label, style) of `series`."""
    for ax, (key, name) in zip(axes, METRICS):
        for rs, label, style in series:
            draw_band(np, ax, rs, key, label, **style)
        ax.set_title(name + suffix, fontsize=9 if suffix else None)
        ax.set_xlabel("iteration")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)


def archives_figure(miqd_plot, np, task, algos):
    """Each algorithm's final archive of its lowest seed (seed 1), one shared colour scale."""
    panels = []
    for a in ordered_algos(algos):
        r = min(algos[a], key=lambda r: r["run"]["seed"])
        folder = os.path.join(r["folder"], "archive")
        try:
            with open(os.path.join(folder, "archive.json")) as f:
                meta = json.load(f)
            fitness = np.load(os.path.join(folder, "fitnesses.npy"))
        except (OSError, ValueError):
            continue
        panels.append((a, r["run"]["seed"], meta, fitness, folder))
    if not panels:
        return None
    finite = np.concatenate([p[3][np.isfinite(p[3])] for p in panels] + [np.array([])])
    vmin, vmax = (float(finite.min()), float(finite.max())) if finite.size else (0.0, 1.0)
    cols = min(4, len(panels))
    rows = (len(panels) + cols - 1) // cols
    plt = miqd_plot.plt
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 4.0 * rows), squeeze=False, layout="constrained")
    im = None
    for ax, (a, seed, meta, fitness, folder) in zip(axes.ravel(), panels):
        values = np.where(np.isfinite(fitness), fitness, np.nan)
        lower, upper, names = meta["lower"], meta["upper"], meta["descriptor_names"]
        if meta["kind"] == "grid":
            im = miqd_plot.draw_grid(ax, values, meta["cells_per_dim"], lower, upper, names)
        elif meta["descriptor_size"] == 2:
            im = miqd_plot.draw_cvt(ax, fitness, np.load(os.path.join(folder, "centroids.npy")), lower, upper, names)
        else:
            ax.text(0.5, 0.5, "CVT in more than 2-D:\nsee scripts/miqd_plot.py", ha="center", va="center")
            ax.set_axis_off()
            continue
        im.set_clim(vmin, vmax)
        ax.set_title(f"{a} (seed {seed})\n{meta['occupied']} of {meta['cells']} cells", fontsize=9)
    for ax in axes.ravel()[len(panels):]:
        ax.set_axis_off()
    if im is not None:
        fig.colorbar(im, ax=axes.ravel().tolist(), label="fitness", shrink=0.8)
    fig.suptitle(f"{task}: final archives, one colour scale")
    return fig


def save(miqd_plot, fig, path):
    miqd_plot.save(fig, path)
    return path


def write_report(study, plan):
    results = collect(study, plan)
    write_results_csv(study, results)
    write_summary(study, plan, results)
    figures = write_figures(study, plan, results)
    print(f"miqd_study: wrote {os.path.join(study, 'results.csv')} ({len(results)} runs), "
          f"{os.path.join(study, 'summary.md')}", file=sys.stderr)
    if figures is None:
        print("miqd_study: no figures: numpy or matplotlib is missing (Debian: apt-get install "
              f"python3-numpy python3-matplotlib) for {sys.executable}; then run\n  "
              f"{sys.executable} {os.path.abspath(__file__)} report --out {study}", file=sys.stderr)
    elif figures:
        print(f"miqd_study: figures {', '.join(os.path.basename(p) for p in figures)}", file=sys.stderr)
    return results


def report(args):
    study = os.path.abspath(args.out)
    plan = load_plan(study)
    if plan is None:
        raise StudyError(f"{study} holds no study.json (written by `run`)")
    write_report(study, plan)
    return 0


def list_budgets(_args):
    for name, b in BUDGETS.items():
        f = b["flags"]
        ev = f["init-teams"] + f["iterations"] * f["batch"]
        print(f"{name}: {b['description']}\n  tasks {', '.join(b['tasks'])}; seeds {', '.join(map(str, b['seeds']))}; "
              f"{len(ALGORITHMS)} algorithms: {len(b['tasks']) * len(b['seeds']) * len(ALGORITHMS)} runs\n"
              f"  flags {' '.join(f'--{k} {v}' for k, v in f.items())}\n"
              f"  per run: {ev} evaluations, {ev * f['episode-length']} environment steps"
              + (f"; {b['task_flags']} per task" if b.get("task_flags") else "")
              + ("; tiny critics (params)" if b.get("params") else ""))
    return 0


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("run", help="run (or continue) the study's runs, then write the results")
    p.add_argument("--budget", required=True, choices=sorted(BUDGETS))
    p.add_argument("--out", required=True, help="the study folder")
    p.add_argument("--miqd-run", help="the program (default: $MIQD_RUN or build/release/examples/miqd-run)")
    p.add_argument("--jobs", type=int, help="runs at a time (default and most: the cores / threads per run)")
    p.add_argument("--algos", help=f"comma-separated subset of the algorithms (default: all {len(ALGORITHMS)})")
    p.add_argument("--tasks", help="comma-separated tasks (default: the budget's)")
    p.add_argument("--seeds", help="comma-separated seeds (default: the budget's)")
    p.add_argument("--threads", type=int, help="--threads of each run (default: the budget's, 1)")
    p.add_argument("--config", help="a miqd-run config file (e.g. its \"params\") for every run")
    p.add_argument("--run-pictures", action="store_true", help="let each miqd-run draw its own pictures too")
    p.set_defaults(func=run_study)
    p = sub.add_parser("report", help="(re)write results.csv, summary.md and the figures")
    p.add_argument("--out", required=True, help="the study folder")
    p.set_defaults(func=report)
    p = sub.add_parser("budgets", help="list the budgets")
    p.set_defaults(func=list_budgets)
    args = parser.parse_args()
    if getattr(args, "jobs", None) is not None and args.jobs < 1:
        parser.error("--jobs must be at least 1")
    if getattr(args, "threads", None) is not None and args.threads < 1:
        parser.error("--threads must be at least 1")
    try:
        return args.func(args)
    except StudyError as e:
        print(f"miqd_study: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
