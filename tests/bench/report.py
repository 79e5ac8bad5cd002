#!/usr/bin/env python3
"""Turns Google Benchmark JSON (tests/bench/run) into a Markdown table and a log-log SVG plot
of time against input size per pipeline stage. Python standard library only.

  report.py results.json [--memory memory.json] [--markdown OUT.md] [--svg OUT.svg]
"""
import argparse
import json
import math
import os
import re

STAGES = ["load", "decompose", "map", "overlay", "trajectories", "glb", "draco", "e2e"]
COLORS = ["#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#111111"]
TO_MS = {"ns": 1e-6, "us": 1e-3, "ms": 1.0, "s": 1e3}


def machine():
    cpu = "unknown CPU"
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return "%s, nproc = %d" % (cpu, os.cpu_count() or 0)


def load(paths):
    runs, doc = {}, {}
    for path in paths:
        d = json.load(open(path))
        doc = doc or d
        _add(d, runs)
    return doc, runs


def _add(doc, runs):
    for b in doc.get("benchmarks", []):
        if b.get("run_type", "iteration") != "iteration" or b.get("error_occurred"):
            continue
        name = re.sub(r"/(iterations|real_time|manual_time):?\d*", "", b["name"])
        b["ms"] = b["real_time"] * TO_MS[b.get("time_unit", "ns")]
        b["cpu_ms"] = b["cpu_time"] * TO_MS[b.get("time_unit", "ns")] if "cpu_time" in b else None
        runs[name] = b


def slope(points):
    """Least-squares slope of log(time) against log(size)."""
    pts = [(math.log(x), math.log(y)) for x, y in points if x > 0 and y > 0]
    if len(pts) < 2:
        return float("nan")
    mx = sum(p[0] for p in pts) / len(pts)
    my = sum(p[1] for p in pts) / len(pts)
    sxx = sum((p[0] - mx) ** 2 for p in pts)
    return sum((p[0] - mx) * (p[1] - my) for p in pts) / sxx if sxx else float("nan")


def series(runs, prefix):
    """stage -> sorted [(faces, ms)] over cases whose name starts with prefix."""
    out = {}
    for name, b in runs.items():
        parts = name.split("/")
        if len(parts) == 3 and parts[0] == "pipeline" and parts[1].startswith(prefix) and "faces" in b:
            out.setdefault(parts[2], []).append((b["faces"], b["ms"]))
    return {k: sorted(v) for k, v in out.items()}


def fmt(ms):
    if ms is None:
        return "-"
    return "%.3g" % ms if ms < 100 else "%.0f" % ms


def markdown(doc, runs, memory):
    ctx = doc.get("context", {})
    lines = ["# Benchmarks", "",
             "Machine: %s; polymorph built Release (`bench` preset; the Debian Google Benchmark library reports itself as %s); run %s." % (machine(), ctx.get("library_build_type", "?"), ctx.get("date", "?")),
             "Produced by `tests/bench/run` (Google Benchmark JSON in build/bench/results.json; "
             "`tests/bench/report.py` wrote this file and time_vs_size.svg).", "",
             "Load average at start: %s (the machine is shared; wall time includes waiting for a core, "
             "so each cell is `wall (cpu of the benchmark thread)`)." % ctx.get("load_avg", "?"), "",
             "## Time per stage (ms)", "",
             "Stages are timed alone on cached inputs (map and overlay single-threaded); e2e is "
             "`pipeline::run` (2 threads, invariant checks) + trajectories + .glb, from meshes in memory.", "",
             "| case | faces A | faces B | patches | " + " | ".join(STAGES) + " |",
             "|---|---:|---:|---:|" + "---:|" * len(STAGES)]
    cases = []
    for name in runs:
        parts = name.split("/")
        if len(parts) == 3 and parts[0] == "pipeline" and parts[1] not in cases:
            cases.append(parts[1])
    for c in cases:
        row = [runs.get("pipeline/%s/%s" % (c, s)) for s in STAGES]
        any_run = next(b for b in row if b)
        patches = next((b["patches"] for b in row if b and "patches" in b), None)
        lines.append("| %s | %d | %d | %s | " % (c, any_run.get("faces_a", 0), any_run.get("faces_b", 0),
                                                  "%d" % patches if patches else "-")
                     + " | ".join(("%s (%s)" % (fmt(b["ms"]), fmt(b["cpu_ms"])) if b else "-") for b in row) + " |")
    blob = series(runs, "blob_")
    lines += ["", "## Growth (procedural blob pairs, log-log slope of time vs A+B faces)", "",
              "| stage | slope | sizes (A+B faces) |", "|---|---:|---|"]
    for s in STAGES:
        if s in blob:
            lines.append("| %s | %.2f | %s |" % (s, slope(blob[s]), ", ".join("%d" % x for x, _ in blob[s])))
    lines += ["", "## Bars (DESIGN.md section 6)", "", "| what | measured | bar | ok |", "|---|---:|---:|---|"]
    paper = runs.get("pipeline/paper_86/e2e")
    if paper:
        lines.append("| paper-sized e2e (%d + %d faces, %d patches), wall (cpu of main thread) | %.0f ms (%.0f ms) | < 500 ms | %s |" % (
            paper["faces_a"], paper["faces_b"], paper.get("patches", 0), paper["ms"], paper["cpu_ms"], "yes" if paper["ms"] < 500 else "NO (wall)"))
    prev = runs.get("pipeline/chain_preview_200k")
    if prev:
        lines.append("| chain preview median wall (%d vertices); mean cpu | %.2f ms; %.2f ms | < 10 ms | %s |" % (
            prev["vertices"], prev["median_ms"], prev["cpu_ms"], "yes" if prev["median_ms"] < 10 else "NO (wall)"))
    if memory:
        ok = memory["peak_rss_mb"] < 2048 and memory["wall_s"] < 5
        lines.append("| `polymorph morph` %d + %d faces: peak RSS / wall | %.0f MB / %.2f s | < 2048 MB / < 5 s | %s |" % (
            memory["faces_a"], memory["faces_b"], memory["peak_rss_mb"], memory["wall_s"], "yes" if ok else "NO"))
    peers = [(n, b) for n, b in runs.items() if n.startswith("peer/")]
    if peers:
        lines += ["", "## Peers in the same run (same patches)", "",
                  "| case | stage | ours (ms) | peer (ms) | peer / ours | check |", "|---|---|---:|---:|---:|---|"]
        groups = {}
        for n, b in peers:
            _, case, what = n.split("/")
            kind, who = what.rsplit("_", 1)
            groups.setdefault((case, kind), {})[who] = b
        for (case, kind), g in sorted(groups.items()):
            ours, peer = g.get("ours"), g.get("cgal")
            if not ours or not peer:
                continue
            check = peer.get("check", "")
            if kind == "overlay":
                same = all(ours.get(k) == peer.get(k) for k in ("V", "E", "F"))
                check = "V/E/F %s: ours %d/%d/%d, CGAL %d/%d/%d" % (
                    "equal" if same else "MISMATCH", ours.get("V", -1), ours.get("E", -1), ours.get("F", -1),
                    peer.get("V", -1), peer.get("E", -1), peer.get("F", -1))
            elif kind == "map":
                check = "flips ours %d, CGAL %d" % (ours.get("flips", -1), peer.get("flips", -1))
            lines.append("| %s | %s | %s | %s | %.2f | %s |" % (case, kind, fmt(ours["ms"]), fmt(peer["ms"]),
                                                              peer["ms"] / ours["ms"], check))
    lines += ["", "![time vs size](time_vs_size.svg)", ""]
    return "\n".join(lines)


def svg(runs):
    blob = series(runs, "blob_")
    W, H, L, R, T, B = 760, 480, 70, 200, 30, 50
    pts = [p for s in blob.values() for p in s]
    if not pts:
        return '<svg xmlns="http://www.w3.org/2000/svg" width="10" height="10"/>'
    x0, x1 = math.floor(math.log10(min(p[0] for p in pts))), math.ceil(math.log10(max(p[0] for p in pts)))
    y0, y1 = math.floor(math.log10(min(p[1] for p in pts))), math.ceil(math.log10(max(p[1] for p in pts)))
    x1, y1 = max(x1, x0 + 1), max(y1, y0 + 1)
    X = lambda v: L + (math.log10(v) - x0) / (x1 - x0) * (W - L - R)
    Y = lambda v: H - B - (math.log10(v) - y0) / (y1 - y0) * (H - T - B)
    o = ['<svg xmlns="http://www.w3.org/2000/svg" width="%d" height="%d" font-family="sans-serif" font-size="12">' % (W, H),
         '<rect width="100%" height="100%" fill="white"/>',
         '<text x="%d" y="18" font-size="14">Time per stage vs input size (procedural blob pairs, log-log)</text>' % L]
    for e in range(x0, x1 + 1):
        x = X(10 ** e)
        o.append('<line x1="%.1f" y1="%d" x2="%.1f" y2="%d" stroke="#ddd"/>' % (x, T, x, H - B))
        o.append('<text x="%.1f" y="%d" text-anchor="middle">1e%d</text>' % (x, H - B + 16, e))
    for e in range(y0, y1 + 1):
        y = Y(10 ** e)
        o.append('<line x1="%d" y1="%.1f" x2="%d" y2="%.1f" stroke="#ddd"/>' % (L, y, W - R, y))
        o.append('<text x="%d" y="%.1f" text-anchor="end">%g ms</text>' % (L - 6, y + 4, 10.0 ** e))
    o.append('<rect x="%d" y="%d" width="%d" height="%d" fill="none" stroke="#333"/>' % (L, T, W - L - R, H - T - B))
    o.append('<text x="%d" y="%d" text-anchor="middle">faces (A + B)</text>' % ((L + W - R) // 2, H - 12))
    k = 0
    for i, s in enumerate(STAGES):
        if s not in blob:
            continue
        c = COLORS[i % len(COLORS)]
        path = " ".join("%.1f,%.1f" % (X(x), Y(y)) for x, y in blob[s])
        o.append('<polyline points="%s" fill="none" stroke="%s" stroke-width="2"/>' % (path, c))
        for x, y in blob[s]:
            o.append('<circle cx="%.1f" cy="%.1f" r="3" fill="%s"/>' % (X(x), Y(y), c))
        ly = T + 14 + 18 * k
        o.append('<line x1="%d" y1="%d" x2="%d" y2="%d" stroke="%s" stroke-width="2"/>' % (W - R + 12, ly - 4, W - R + 32, ly - 4, c))
        o.append('<text x="%d" y="%d">%s (slope %.2f)</text>' % (W - R + 38, ly, s, slope(blob[s])))
        k += 1
    o.append("</svg>")
    return "\n".join(o)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("results", nargs="+")
    ap.add_argument("--memory")
    ap.add_argument("--markdown")
    ap.add_argument("--svg")
    a = ap.parse_args()
    doc, runs = load(a.results)
    memory = json.load(open(a.memory)) if a.memory and os.path.exists(a.memory) else None
    md = markdown(doc, runs, memory)
    if a.markdown:
        open(a.markdown, "w").write(md)
    else:
        print(md)
    if a.svg:
        open(a.svg, "w").write(svg(runs))


if __name__ == "__main__":
    main()
