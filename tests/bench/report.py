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
# Lines of the peer binary in the plot: CGAL dashed; our mean-value map (the stage "map" is the
# default area map after prepare_for_mapping) dotted.
PEER_LINES = {"map_mvc_ours": ("ours mean-value map", "#2ca02c"), "map_mvc_cgal": ("CGAL MVC map", "#2ca02c"),
              "overlay_cgal": ("CGAL overlay", "#d62728")}
TO_MS = {"ns": 1e-6, "us": 1e-3, "ms": 1.0, "s": 1e3}


def cgal_version():
    try:
        for line in open("/usr/include/CGAL/version.h"):
            m = re.match(r"#define CGAL_VERSION\s+(\S+)", line)
            if m:
                return m.group(1)
    except OSError:
        pass
    return "?"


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
        try:
            d = json.load(open(path))
        except (OSError, ValueError) as e:
            print("report.py: skipping %s (%s)" % (path, e))
            continue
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


def series(runs, prefix, key="ms", group="pipeline", stages=None):
    """stage -> sorted [(faces, time)] over cases whose name starts with prefix; key is "ms"
    (wall) or "cpu_ms" (CPU of the benchmark thread)."""
    out = {}
    for name, b in runs.items():
        parts = name.split("/")
        if (len(parts) == 3 and parts[0] == group and parts[1].startswith(prefix) and "faces" in b and b.get(key)
                and (stages is None or parts[2] in stages)):
            out.setdefault(parts[2], []).append((b["faces"], b[key]))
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
             "How to reproduce: `tests/bench/run` (builds the `bench` preset, runs `polymorph_bench` and "
             "`polymorph_peer_bench`, the memory case, then this report); `tests/bench/run --no-build --filter REGEX` for "
             "a subset; `ctest --preset release -R Oracle` runs the CGAL correctness oracle (overlay counts, mean-value "
             "uv) on spot_dec300 / blub_dec300.", "",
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
    blob, blob_cpu = series(runs, "blob_"), series(runs, "blob_", "cpu_ms")
    peer_w = series(runs, "blob_", "ms", "peer", PEER_LINES)
    peer_c = series(runs, "blob_", "cpu_ms", "peer", PEER_LINES)
    lines += ["", "## Growth (procedural blob pairs, log-log slope of time vs A+B faces)", "",
              "Least-squares slope of log(time) against log(faces A + B). The CPU column is the benchmark thread "
              "(e2e runs on 2 threads, so its CPU slope covers the main thread only); on a shared machine the CPU "
              "slope is the steadier one.", "",
              "| stage | slope (wall) | slope (cpu) | sizes (A+B faces) |", "|---|---:|---:|---|"]
    for s in STAGES:
        if s in blob:
            lines.append("| %s | %.2f | %.2f | %s |" % (s, slope(blob[s]), slope(blob_cpu.get(s, [])),
                                                       ", ".join("%d" % x for x, _ in blob[s])))
    for k, (label, _) in PEER_LINES.items():
        if k in peer_w:
            lines.append("| peer: %s | %.2f | %.2f | %s |" % (label, slope(peer_w[k]), slope(peer_c.get(k, [])),
                                                              ", ".join("%d" % x for x, _ in peer_w[k])))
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
        lines.append("| `polymorph morph` %d + %d faces: peak RSS / wall (user + sys CPU) | %.0f MB / %.2f s (%s) | < 2048 MB / < 5 s | %s |" % (
            memory["faces_a"], memory["faces_b"], memory["peak_rss_mb"], memory["wall_s"],
            "%.2f s" % memory["cpu_s"] if "cpu_s" in memory else "-", "yes" if ok else "NO"))
    lines += peer_bars(runs)
    if memory and memory.get("timings_ms"):
        wall, cpu = memory["timings_ms"], memory.get("cpu_ms") or {}
        order = ["load", "decompose", "map", "align", "overlay", "check", "trajectory_weights", "trajectories", "export"]
        stages = [k for k in order if k in wall] + sorted(k for k in wall if k not in order and k != "total")
        lines += ["", "### The memory case by stage", "",
                  "`polymorph morph` on the 2 x ~200k case (%d merged vertices, %d merged faces); load average before the run %s. "
                  "Each cell is `wall (CPU of the whole process)` in ms, from the stats' timings_ms and cpu_ms." % (
                      memory.get("merged_vertices") or 0, memory.get("merged_faces") or 0,
                      ", ".join("%.2f" % x for x in memory.get("loadavg_before", [])) or "-"), "",
                  "| " + " | ".join(stages) + " |", "|" + "---:|" * len(stages),
                  "| " + " | ".join("%.0f (%s)" % (wall[k], "%.0f" % cpu[k] if k in cpu else "-") for k in stages) + " |"]
    lines += peer_section(runs)
    lines += ["", "![time vs size](time_vs_size.svg)", ""]
    return "\n".join(lines)


def peer_bars(runs):
    """Bar rows for the peers: worst case over the peer cases."""
    maps, ovs = [], []
    for name, b in runs.items():
        parts = name.split("/")
        if len(parts) != 3 or parts[0] != "peer":
            continue
        if parts[2] in ("map_mvc_cgal", "map_mvc_cgal_sparselu") and runs.get("peer/%s/map_mvc_ours" % parts[1]):
            maps.append((ratio(b, runs["peer/%s/map_mvc_ours" % parts[1]]), parts[1] + (", SparseLU" if "sparselu" in parts[2] else "")))
        if parts[2] == "overlay_cgal" and runs.get("peer/%s/overlay_ours" % parts[1]):
            ovs.append((ratio(b, runs["peer/%s/overlay_ours" % parts[1]]), parts[1], b.get("mismatched_patches", -1)))
    rows = []
    if maps:
        r, c = min(maps)
        rows.append("| mapping: CGAL MVC / ours mean_value, CPU, worst case over cases and CGAL solvers (%s) | %.2f | >= 1 | %s |" % (c, r, "yes" if r >= 1 else "NO"))
    if ovs:
        r, c, _ = min(ovs)
        bad = sum(m != 0 for _, _, m in ovs)
        rows.append("| overlay: CGAL overlay / ours, CPU, worst case (%s); cases with count mismatches | %.2f; %d of %d | >= 3; 0 | %s |" % (
            c, r, bad, len(ovs), "yes" if r >= 3 and bad == 0 else "NO"))
    return rows


def ratio(peer, ours):
    """peer / ours on the CPU time of the benchmark thread (both single-threaded), else wall."""
    if not peer or not ours:
        return None
    if peer.get("cpu_ms") and ours.get("cpu_ms"):
        return peer["cpu_ms"] / ours["cpu_ms"]
    return peer["ms"] / ours["ms"]


def cell(b):
    return "%s (%s)" % (fmt(b["cpu_ms"]), fmt(b["ms"])) if b else "-"


def peer_section(runs):
    cases = []
    for name in runs:
        parts = name.split("/")
        if len(parts) == 3 and parts[0] == "peer" and parts[1] not in cases:
            cases.append(parts[1])
    if not cases:
        return []
    get = lambda c, w: runs.get("peer/%s/%s" % (c, w))
    out = ["", "## Peers in the same run, on the same patches", "",
           "Binary `polymorph_peer_bench` (tests/bench/peers.cpp, CGAL %s). Every cell is `cpu (wall)` in ms for all "
           "patches of the case, one after another on one thread; ratios are CGAL / ours on CPU time (the machine is "
           "shared, so wall time includes waiting for a core). Inputs are prepared untimed (the refined decomposition; "
           "CGAL Surface_mesh per patch side; the exact input segments)." % cgal_version(), "",
           "### Mapping: CGAL `Mean_value_coordinates_parameterizer_3` vs our `map_patch`", "",
           "CGAL gets our polygon border (a border parameterizer that puts each boundary vertex where our map put it) and "
           "its default solver (Eigen BiCGSTAB + IncompleteLUT), and again with Eigen SparseLU. Ours is `map_patch` with "
           "`mean_value` (the same weights) and with the default `area` (a mean-value start with area-reducing "
           "reweighting: a different map, shown for scale). `uv diff` is the largest distance between CGAL's and our "
           "mean-value uv (polygon circumradius 1); flips are inverted or zero-area triangles (exact orientation).", "",
           "| case | faces A+B | patches | ours mean_value | ours area | CGAL MVC | CGAL MVC SparseLU | CGAL / ours mean_value | CGAL SparseLU / ours mean_value | CGAL / ours area | uv diff | flips ours / CGAL |",
           "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|"]
    for c in cases:
        mvc, area, cg, lu = get(c, "map_mvc_ours"), get(c, "map_area_ours"), get(c, "map_mvc_cgal"), get(c, "map_mvc_cgal_sparselu")
        if not (mvc and cg):
            continue
        r1, r2, r3 = ratio(cg, mvc), ratio(cg, area), ratio(lu, mvc)
        out.append("| %s | %d | %d | %s | %s | %s | %s | **%.2f** | %s | %s | %.1e | %d / %d |" % (
            c, cg.get("faces", 0), cg.get("patches", 0), cell(mvc), cell(area), cell(cg), cell(lu), r1,
            "**%.2f**" % r3 if r3 else "-", "%.2f" % r2 if r2 else "-",
            max(cg.get("uv_diff", float("nan")), lu.get("uv_diff", 0.0) if lu else 0.0), mvc.get("flips", -1), cg.get("flips", -1)))
    out += ["", "### Overlay: `CGAL::overlay` of two exact `Arrangement_2` vs our `overlay_patch`", "",
            "Arr_segment_traits_2 over Exact_predicates_exact_constructions_kernel. Ours includes the triangulation of "
            "the convex cells; CGAL's overlay time excludes building its two input arrangements (shown apart, "
            "`insert_non_intersecting_curves`). Counts: V / E / F summed over patches, F with one unbounded face per "
            "patch; ours are counted on the overlay before cell triangulation (edges on an input edge; faces = "
            "triangles joined across cell diagonals), see tests/bench/cgal_peer.h. `mismatched` is the number of "
            "patches whose counts differ.", "",
            "| case | faces A+B | patches | ours | CGAL overlay | CGAL arrangements | CGAL / ours | (CGAL arr. + overlay) / ours | V / E / F ours | V / E / F CGAL | mismatched |",
            "|---|---:|---:|---:|---:|---:|---:|---:|---|---|---:|"]
    for c in cases:
        ours, cg, arr = get(c, "overlay_ours"), get(c, "overlay_cgal"), get(c, "arrangements_cgal")
        if not (ours and cg):
            continue
        r = ratio(cg, ours)
        both = (cg["cpu_ms"] + arr["cpu_ms"]) / ours["cpu_ms"] if arr else None
        vef = lambda b: "%d / %d / %d" % (b.get("V", -1), b.get("E", -1), b.get("F", -1))
        out.append("| %s | %d | %d | %s | %s | %s | **%.2f** | %s | %s | %s | %d |" % (
            c, cg.get("faces", 0), cg.get("patches", 0), cell(ours), cell(cg), cell(arr), r,
            "%.2f" % both if both else "-", vef(ours), vef(cg), cg.get("mismatched_patches", -1)))
    return out


def svg(runs):
    """Two log-log panels, wall time and CPU time of the benchmark thread, per stage over the
    procedural blob pairs, with the CGAL peers dashed; slopes in the legends."""
    panels = [("wall time", series(runs, "blob_", "ms"), series(runs, "blob_", "ms", "peer", PEER_LINES)),
              ("CPU time of the benchmark thread", series(runs, "blob_", "cpu_ms"),
               series(runs, "blob_", "cpu_ms", "peer", PEER_LINES))]
    pts = [p for _, a, b in panels for s in list(a.values()) + list(b.values()) for p in s]
    if not pts:
        return '<svg xmlns="http://www.w3.org/2000/svg" width="10" height="10"/>'
    PW, H, L, R, T, B = 660, 500, 75, 270, 50, 50
    x0, x1 = math.floor(math.log10(min(p[0] for p in pts))), math.ceil(math.log10(max(p[0] for p in pts)))
    y0, y1 = math.floor(math.log10(min(p[1] for p in pts))), math.ceil(math.log10(max(p[1] for p in pts)))
    x1, y1 = max(x1, x0 + 1), max(y1, y0 + 1)
    o = ['<svg xmlns="http://www.w3.org/2000/svg" width="%d" height="%d" font-family="sans-serif" font-size="12">' % (2 * PW, H),
         '<rect width="100%" height="100%" fill="white"/>',
         '<text x="%d" y="20" font-size="15">Time per stage vs input size, procedural blob pairs (log-log; dashed: CGAL peers on the same patches, dotted: our mean-value map there)</text>' % L]
    for n, (title, blob, peers) in enumerate(panels):
        ox = n * PW
        X = lambda v, ox=ox: ox + L + (math.log10(v) - x0) / (x1 - x0) * (PW - L - R)
        Y = lambda v: H - B - (math.log10(v) - y0) / (y1 - y0) * (H - T - B)
        o.append('<text x="%d" y="%d" font-size="13">%s</text>' % (ox + L, T - 8, title))
        for e in range(x0, x1 + 1):
            x = X(10 ** e)
            o.append('<line x1="%.1f" y1="%d" x2="%.1f" y2="%d" stroke="#ddd"/>' % (x, T, x, H - B))
            o.append('<text x="%.1f" y="%d" text-anchor="middle">1e%d</text>' % (x, H - B + 16, e))
        for e in range(y0, y1 + 1):
            y = Y(10 ** e)
            o.append('<line x1="%d" y1="%.1f" x2="%d" y2="%.1f" stroke="#ddd"/>' % (ox + L, y, ox + PW - R, y))
            o.append('<text x="%d" y="%.1f" text-anchor="end">%g ms</text>' % (ox + L - 6, y + 4, 10.0 ** e))
        o.append('<rect x="%d" y="%d" width="%d" height="%d" fill="none" stroke="#333"/>' % (ox + L, T, PW - L - R, H - T - B))
        o.append('<text x="%d" y="%d" text-anchor="middle">faces (A + B)</text>' % (ox + (L + PW - R) // 2, H - 12))
        items = [(s, s, COLORS[i % len(COLORS)], blob[s], False) for i, s in enumerate(STAGES) if s in blob]
        items += [(k, label, c, peers[k], True) for k, (label, c) in PEER_LINES.items() if k in peers]
        for k, (_, label, c, data, dashed) in enumerate(items):
            dash = (' stroke-dasharray="2,3"' if "ours" in label else ' stroke-dasharray="6,4"') if dashed else ""
            path = " ".join("%.1f,%.1f" % (X(x), Y(y)) for x, y in data)
            o.append('<polyline points="%s" fill="none" stroke="%s" stroke-width="2"%s/>' % (path, c, dash))
            for x, y in data:
                if dashed:
                    o.append('<rect x="%.1f" y="%.1f" width="6" height="6" fill="%s"/>' % (X(x) - 3, Y(y) - 3, c))
                else:
                    o.append('<circle cx="%.1f" cy="%.1f" r="3" fill="%s"/>' % (X(x), Y(y), c))
            ly = T + 14 + 18 * k
            lx = ox + PW - R + 10
            o.append('<line x1="%d" y1="%d" x2="%d" y2="%d" stroke="%s" stroke-width="2"%s/>' % (lx, ly - 4, lx + 20, ly - 4, c, dash))
            o.append('<text x="%d" y="%d">%s (slope %.2f)</text>' % (lx + 26, ly, label, slope(data)))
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
