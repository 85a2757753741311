#!/usr/bin/python3
"""A run report for the browser: one self-contained static page of one or more run folders.

    scripts/miqd_report.py runs/miqd-halfcheetah runs/pga-halfcheetah --out report/
    scripts/miqd_report.py /path/to/study --out report/        # a miqd_study.py folder

report/index.html opens from the file system (no server, no network: its script and style
are inside it, the videos and figures beside it). Per run: the archive as a heatmap (a
square per cell of a 2-D grid; otherwise a point per elite, for each pair of descriptor
dimensions), where hovering an elite shows its cell, fitness and descriptor and clicking it
plays its video; the curves (QD-score, coverage, max fitness); the config. Several runs
are compared on one set of curves per task, a mean line and a band of one standard
deviation over the seeds of each algorithm. A study folder adds its summary tables and
figures.

Videos are rendered by `miqd-run evaluate --cell N --video` for --videos elites per run
(the fittest first, then the elites farthest from those chosen in the descriptor box, as
`miqd-run gallery` picks them; --videos all renders every elite), MaMuJoCo tasks only. A
video already in the folder is kept, so a report rebuilt over the same folder renders only
what is new.
"""
import argparse
import csv
import glob
import html
import json
import math
import os
import re
import shutil
import subprocess
import sys

import numpy as np

METRICS = (("qd_score", "QD-score"), ("coverage", "coverage"), ("max_fitness", "max fitness"))
# viridis at five stops, interpolated linearly
VIRIDIS = [(68, 1, 84), (59, 82, 139), (33, 145, 140), (94, 201, 98), (253, 231, 37)]


def colour(t):
    t = min(max(t, 0.0), 1.0) * (len(VIRIDIS) - 1)
    i = min(int(t), len(VIRIDIS) - 2)
    f = t - i
    r, g, b = (round(a + (b_ - a) * f) for a, b_ in zip(VIRIDIS[i], VIRIDIS[i + 1]))
    return f"#{r:02x}{g:02x}{b:02x}"


class Run:
    """One run folder: its config, metrics and one generation of its archive."""

    def __init__(self, folder):
        self.folder = os.path.abspath(folder)
        with open(os.path.join(self.folder, "config.json")) as f:
            self.config = json.load(f)
        self.metrics = {}
        path = os.path.join(self.folder, "metrics.csv")
        if os.path.exists(path):
            with open(path) as f:
                rows = list(csv.DictReader(f))
            for key in ["iteration"] + [m for m, _ in METRICS]:
                self.metrics[key] = [float(r[key]) for r in rows if r.get(key) not in (None, "")]
        archive = os.path.realpath(os.path.join(self.folder, "archive"))  # one generation, read together
        self.archive = None
        if os.path.exists(os.path.join(archive, "archive.json")):
            with open(os.path.join(archive, "archive.json")) as f:
                self.archive = json.load(f)
            self.cells = np.load(os.path.join(archive, "cells.npy"))
            self.fitness = np.load(os.path.join(archive, "fitnesses.npy"))[self.cells]
            self.descriptors = np.load(os.path.join(archive, "descriptors.npy"))[self.cells]
        self.task = self.config.get("task", "?")
        self.algo = self.config.get("algo", "?")
        self.seed = self.config.get("seed", "?")
        self.id = re.sub(r"[^A-Za-z0-9]+", "-", f"{self.algo}-{self.task}-seed{self.seed}-{os.path.basename(self.folder)}")

    def spread(self, k):
        """Up to k cells: the fittest elite's, then farthest-point sampling in the scaled box
        (miqd-run gallery's pick)."""
        n = len(self.cells)
        if n == 0:
            return []
        lower = np.array(self.archive["lower"], dtype=float)
        span = np.array(self.archive["upper"], dtype=float) - lower
        x = (self.descriptors.astype(float) - lower) / np.where(span > 0, span, 1.0)
        best = int(np.lexsort((self.cells, -self.fitness))[0])
        picked = [best]
        nearest = np.full(n, np.inf)
        while len(picked) < min(k, n):
            nearest = np.minimum(nearest, ((x - x[picked[-1]]) ** 2).sum(axis=1))
            nearest[picked] = -1.0
            picked.append(int(np.flatnonzero(nearest == nearest.max())[0]))  # cells are increasing: ties to the lower
        return [int(self.cells[i]) for i in picked]


def render_videos(run, out, count, miqd_run, size):
    """Renders the videos of `count` elites of `run` ('all': every elite) into out/videos;
    returns {cell: relative path}. Skipped (with a note) for tasks without pictures."""
    if run.archive is None or len(run.cells) == 0 or count == 0:
        return {}, ""
    if run.task == "coop-point":
        return {}, "coop-point has no pictures: no videos"
    cells = [int(c) for c in run.cells] if count == "all" else run.spread(int(count))
    videos, problems = {}, []
    os.makedirs(os.path.join(out, "videos"), exist_ok=True)
    for cell in cells:
        rel = f"videos/{run.id}-cell-{cell}.mp4"
        path = os.path.join(out, rel)
        if not os.path.exists(path):
            done = subprocess.run([miqd_run, "evaluate", "--out", run.folder, "--cell", str(cell), "--video", path,
                                   "--size", size], capture_output=True, text=True)
            if done.returncode != 0:
                problems.append(f"cell {cell}: {done.stderr.strip().splitlines()[-1] if done.stderr.strip() else 'failed'}")
                continue
        videos[cell] = rel
        print(f"miqd_report: {run.id}: video of cell {cell}", file=sys.stderr)
    return videos, "; ".join(problems)


def heatmap(run, videos):
    """The archive as SVG: one element (class "cell") per elite, with its cell, fitness,
    descriptor and video in data attributes."""
    a = run.archive
    if a is None or len(run.cells) == 0:
        return "<p>No archive yet.</p>"
    lo, hi = float(run.fitness.min()), float(run.fitness.max())
    scale = (lambda f: (f - lo) / (hi - lo)) if hi > lo else (lambda f: 1.0)
    names = a.get("descriptor_names") or [f"descriptor {k}" for k in range(a["descriptor_size"])]

    def attributes(i):
        cell, fit = int(run.cells[i]), float(run.fitness[i])
        desc = " ".join(f"{float(v):.3f}" for v in run.descriptors[i])
        return (f'class="cell" data-run="{run.id}" data-cell="{cell}" data-fitness="{fit:.6g}" '
                f'data-descriptor="{desc}" data-video="{videos.get(cell, "")}" fill="{colour(scale(fit))}"'
                + (' stroke="#fff" stroke-width="0.6"' if cell in videos else ""))

    size, pad = 300, 34
    figures = []
    if a["kind"] == "grid" and a["descriptor_size"] == 2:
        n0, n1 = a["cells_per_dim"]
        w, h = size / n0, size / n1
        items = []
        for i, cell in enumerate(run.cells):
            i0, i1 = divmod(int(cell), n1)  # row-major, the first descriptor most significant
            items.append(f'<rect x="{pad + i0 * w:.2f}" y="{(n1 - 1 - i1) * h:.2f}" width="{w:.2f}" height="{h:.2f}" '
                         f'{attributes(i)}/>')
        figures.append(svg_frame(items, size, pad, names[0], names[1], a["lower"][:2], a["upper"][:2]))
    else:
        dims = min(a["descriptor_size"], 4)
        pairs = [(p, q) for p in range(dims) for q in range(p + 1, dims)] or [(0, 0)]
        for p, q in pairs:
            items = []
            for i in range(len(run.cells)):
                x = (float(run.descriptors[i][p]) - a["lower"][p]) / (a["upper"][p] - a["lower"][p])
                y = (float(run.descriptors[i][q]) - a["lower"][q]) / (a["upper"][q] - a["lower"][q]) if q != p else 0.5
                items.append(f'<circle cx="{pad + x * size:.2f}" cy="{(1 - y) * size:.2f}" r="3.2" {attributes(i)}/>')
            figures.append(svg_frame(items, size, pad, names[p], names[q] if q != p else "",
                                     [a["lower"][p], a["lower"][q]], [a["upper"][p], a["upper"][q]]))
    legend = (f'<div class="legend">fitness <span style="background:linear-gradient(90deg,'
              + ",".join(colour(t / 4) for t in range(5)) + f')"></span> {lo:.4g} … {hi:.4g}; '
              f'{len(run.cells)} elites of {a["cells"]} cells; outlined: with a video</div>')
    return '<div class="maps">' + "".join(figures) + "</div>" + legend


def svg_frame(items, size, pad, xlabel, ylabel, lower, upper):
    return (f'<svg class="map" viewBox="0 0 {size + pad + 4} {size + pad}" width="{size + pad + 4}" '
            f'height="{size + pad}"><rect x="{pad}" y="0" width="{size}" height="{size}" fill="#f2f2f2"/>'
            + "".join(items)
            + f'<text x="{pad + size / 2}" y="{size + 26}" text-anchor="middle">{html.escape(xlabel)}</text>'
            f'<text x="{pad}" y="{size + 14}" class="tick">{lower[0]:g}</text>'
            f'<text x="{pad + size}" y="{size + 14}" text-anchor="end" class="tick">{upper[0]:g}</text>'
            f'<text transform="translate(12 {size / 2}) rotate(-90)" text-anchor="middle">{html.escape(ylabel)}</text>'
            f'<text x="{pad - 3}" y="{size}" text-anchor="end" class="tick">{lower[1]:g}</text>'
            f'<text x="{pad - 3}" y="10" text-anchor="end" class="tick">{upper[1]:g}</text></svg>')


def curves(groups, metric, label):
    """One SVG of `metric` against the iteration: per group (label -> runs), the mean over
    its runs and a band of one standard deviation (runs cut to their common length)."""
    width, height, pad = 360, 200, 62
    series = []
    for name, runs in groups.items():
        ys = [r.metrics.get(metric, []) for r in runs if r.metrics.get(metric)]
        if not ys:
            continue
        n = min(len(y) for y in ys)
        x = runs[0].metrics["iteration"][:n]
        y = np.array([v[:n] for v in ys])
        series.append((name, np.array(x), y.mean(axis=0), y.std(axis=0), len(ys)))
    if not series:
        return ""
    xmax = max(float(s[1].max()) for s in series) or 1.0
    ymin = min(float((s[2] - s[3]).min()) for s in series)
    ymax = max(float((s[2] + s[3]).max()) for s in series)
    if ymax <= ymin:
        ymax = ymin + 1.0
    X = lambda v: pad + (v / xmax) * (width - pad - 8)  # noqa: E731
    Y = lambda v: 8 + (1 - (v - ymin) / (ymax - ymin)) * (height - 40)  # noqa: E731
    palette = ["#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22"]
    parts = []
    for k, (name, x, mean, sd, n) in enumerate(series):
        c = palette[k % len(palette)]
        if n > 1:
            band = [f"{X(a):.1f},{Y(b):.1f}" for a, b in zip(x, mean + sd)] + \
                   [f"{X(a):.1f},{Y(b):.1f}" for a, b in zip(x[::-1], (mean - sd)[::-1])]
            parts.append(f'<polygon points="{" ".join(band)}" fill="{c}" opacity="0.18"/>')
        line = " ".join(f"{X(a):.1f},{Y(b):.1f}" for a, b in zip(x, mean))
        parts.append(f'<polyline points="{line}" fill="none" stroke="{c}" stroke-width="1.8"/>')
        parts.append(f'<text x="{pad + 6}" y="{20 + 13 * k}" fill="{c}" class="tick">{html.escape(name)}'
                     f'{f" (mean of {n}, ±1 sd)" if n > 1 else ""}</text>')
    axes = (f'<line x1="{pad}" y1="{height - 32}" x2="{width - 8}" y2="{height - 32}" stroke="#999"/>'
            f'<line x1="{pad}" y1="8" x2="{pad}" y2="{height - 32}" stroke="#999"/>'
            f'<text x="{pad}" y="{height - 18}" class="tick">0</text>'
            f'<text x="{width - 8}" y="{height - 18}" text-anchor="end" class="tick">{xmax:g}</text>'
            f'<text x="{(width + pad) / 2}" y="{height - 4}" text-anchor="middle" class="tick">iteration</text>'
            f'<text x="{pad - 3}" y="{Y(ymax) + 4:.1f}" text-anchor="end" class="tick">{ymax:.4g}</text>'
            f'<text x="{pad - 3}" y="{Y(ymin):.1f}" text-anchor="end" class="tick">{ymin:.4g}</text>')
    return (f'<figure class="curve"><svg viewBox="0 0 {width} {height}" width="{width}" height="{height}">'
            f"{axes}{''.join(parts)}</svg><figcaption>{label}</figcaption></figure>")


def markdown(text):
    """The study's summary.md as HTML: headings, pipe tables and paragraphs."""
    out, table = [], []

    def flush():
        if table:
            rows = [r for r in table if not re.fullmatch(r"\|?[\s:|-]+\|?", r)]
            cells = [[html.escape(c.strip()) for c in r.strip().strip("|").split("|")] for r in rows]
            out.append("<table><tr>" + "".join(f"<th>{c}</th>" for c in cells[0]) + "</tr>"
                       + "".join("<tr>" + "".join(f"<td>{c}</td>" for c in r) + "</tr>" for r in cells[1:]) + "</table>")
            table.clear()

    for line in text.splitlines():
        if line.startswith("|"):
            table.append(line)
            continue
        flush()
        if m := re.match(r"(#+)\s+(.*)", line):
            level = min(len(m.group(1)) + 2, 6)
            out.append(f"<h{level}>{html.escape(m.group(2))}</h{level}>")
        elif line.strip():
            out.append(f"<p>{html.escape(line)}</p>")
    flush()
    return "\n".join(out)


PAGE = """<!doctype html>
<html><head><meta charset="utf-8"><title>{title}</title><style>
body {{ font: 14px/1.4 system-ui, sans-serif; margin: 24px; color: #222; max-width: 1400px; }}
h1 {{ font-size: 22px; }} h2 {{ font-size: 18px; margin-top: 32px; border-bottom: 1px solid #ddd; }}
.run {{ display: flex; flex-wrap: wrap; gap: 18px; align-items: flex-start; }}
.maps {{ display: flex; flex-wrap: wrap; gap: 8px; }}
.map text, .curve text {{ font-size: 11px; fill: #444; }} .tick {{ font-size: 10px; }}
.cell {{ cursor: pointer; }} .cell:hover {{ stroke: #000; stroke-width: 1.5; }}
.legend span {{ display: inline-block; width: 90px; height: 10px; vertical-align: middle; }}
.info {{ min-height: 3em; font-family: monospace; white-space: pre; }}
video {{ background: #111; max-width: 480px; }}
figure {{ margin: 0; }} table {{ border-collapse: collapse; }} td, th {{ border: 1px solid #ccc; padding: 2px 6px; }}
details pre {{ max-height: 300px; overflow: auto; background: #f6f6f6; padding: 8px; }}
img.figure {{ max-width: 100%; }}
</style></head><body>
<h1>{title}</h1>
{body}
<script>
for (const cell of document.querySelectorAll('.cell')) {{
  const run = cell.dataset.run;
  const info = document.getElementById('info-' + run);
  cell.addEventListener('mouseenter', () => {{
    info.textContent = 'cell ' + cell.dataset.cell + '   fitness ' + cell.dataset.fitness +
        '\\ndescriptor ' + cell.dataset.descriptor + (cell.dataset.video ? '' : '\\n(no video: raise --videos)');
  }});
  cell.addEventListener('click', () => {{
    const player = document.getElementById('player-' + run);
    if (!cell.dataset.video) {{ info.textContent += '\\nno video rendered for cell ' + cell.dataset.cell; return; }}
    player.src = cell.dataset.video;
    player.dataset.cell = cell.dataset.cell;
    player.play();
  }});
}}
</script></body></html>
"""


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("folders", nargs="+", help="run folders, or study folders (miqd_study.py)")
    parser.add_argument("--out", required=True, help="the report folder (index.html, videos/, figures/)")
    parser.add_argument("--videos", default="9", help="elites filmed per run, or 'all' [default: 9]")
    parser.add_argument("--size", default="320x320", help="the videos' frame size [default: 320x320]")
    parser.add_argument("--miqd-run", default=None, help="the miqd-run that wrote the runs (evaluate replays "
                        "exactly only with the build that wrote the folder) [default: on PATH, or build/release]")
    parser.add_argument("--max-archives", type=int, default=12, help="runs shown with their archive [default: 12]")
    args = parser.parse_args()
    if args.videos != "all" and not (args.videos.isdigit()):
        parser.error(f"--videos must be a number or 'all', got {args.videos!r}")
    here = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    miqd_run = args.miqd_run or shutil.which("miqd-run") or os.path.join(here, "build/release/examples/miqd-run")
    os.makedirs(args.out, exist_ok=True)

    runs, studies = [], []
    for folder in args.folders:
        if os.path.exists(os.path.join(folder, "study.json")):
            studies.append(folder)
            for config in sorted(glob.glob(os.path.join(folder, "runs", "**", "config.json"), recursive=True)):
                runs.append(Run(os.path.dirname(config)))
        elif os.path.exists(os.path.join(folder, "config.json")):
            runs.append(Run(folder))
        else:
            parser.error(f"{folder}: neither a run folder (config.json) nor a study folder (study.json)")
    if not runs:
        parser.error("no run to report")

    body = []
    for folder in studies:
        body.append(f"<h2>Study {html.escape(os.path.abspath(folder))}</h2>")
        summary = os.path.join(folder, "summary.md")
        if os.path.exists(summary):
            with open(summary) as f:
                body.append(markdown(f.read()))
        os.makedirs(os.path.join(args.out, "figures"), exist_ok=True)
        for png in sorted(glob.glob(os.path.join(folder, "*.png"))):
            name = f"{re.sub(r'[^A-Za-z0-9]+', '-', os.path.abspath(folder))}-{os.path.basename(png)}"
            shutil.copyfile(png, os.path.join(args.out, "figures", name))
            body.append(f'<figure><img class="figure" src="figures/{name}" alt="{html.escape(os.path.basename(png))}">'
                        f"<figcaption>{html.escape(os.path.basename(png))}</figcaption></figure>")

    tasks = sorted({r.task for r in runs})
    if len(runs) > 1:
        for task in tasks:
            groups = {}
            for r in runs:
                if r.task == task:
                    groups.setdefault(r.algo, []).append(r)
            count = sum(len(v) for v in groups.values())
            if count < 2:
                continue
            body.append(f"<h2>{html.escape(task)}: {count} runs compared</h2>"
                        '<div class="run">' + "".join(curves(groups, m, l) for m, l in METRICS) + "</div>")

    for r in runs[: args.max_archives]:
        videos, note = render_videos(r, args.out, args.videos, miqd_run, args.size)
        it = r.archive.get("iteration", "?") if r.archive else "?"
        body.append(f'<h2 id="{r.id}">{html.escape(r.algo)} on {html.escape(r.task)}, seed {html.escape(str(r.seed))}'
                    f' <small>({html.escape(r.folder)}, iteration {it})</small></h2><div class="run">'
                    f"<div>{heatmap(r, videos)}</div>"
                    f'<div><div class="info" id="info-{r.id}">hover an elite; click it to play its video</div>'
                    f'<video id="player-{r.id}" controls muted playsinline width="320"></video>'
                    + (f"<p>{html.escape(note)}</p>" if note else "") + "</div>"
                    + "".join(curves({r.algo: [r]}, m, l) for m, l in METRICS) + "</div>"
                    f"<details><summary>config.json</summary><pre>{html.escape(json.dumps(r.config, indent=2))}</pre>"
                    "</details>")
    if len(runs) > args.max_archives:
        body.append(f"<p>{len(runs) - args.max_archives} more runs are in the comparison only (--max-archives).</p>")

    title = "miqd report: " + ", ".join(sorted({f"{r.algo} on {r.task}" for r in runs}))[:200]
    with open(os.path.join(args.out, "index.html.tmp"), "w") as f:
        f.write(PAGE.format(title=html.escape(title), body="\n".join(body)))
    os.replace(os.path.join(args.out, "index.html.tmp"), os.path.join(args.out, "index.html"))
    print(f"miqd_report: wrote {os.path.join(args.out, 'index.html')} ({len(runs)} runs)")


if __name__ == "__main__":
    main()
