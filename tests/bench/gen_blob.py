#!/usr/bin/env python3
"""Writes a procedural star-shaped blob as OBJ: a frequency-n geodesic octahedron (8 n^2
triangles) with jittered vertices and a smooth radial displacement (like tests/support
net_cases.h blob_data), and optionally the octahedral feature net of two such OBJ files."""
import json
import math
import random
import sys


def blob(n, seed):
    c = [(1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1)]
    faces = [(0, 2, 4), (2, 1, 4), (1, 3, 4), (3, 0, 4), (2, 0, 5), (1, 2, 5), (3, 1, 5), (0, 3, 5)]
    pos, ids, tris = [], {}, []

    def vid(p):
        key = tuple(round(x * 1e7) for x in p)
        if key not in ids:
            ids[key] = len(pos)
            pos.append(p)
        return ids[key]

    for f in faces:
        a, b, cc = c[f[0]], c[f[1]], c[f[2]]

        def P(i, j):
            return vid(tuple((a[k] * (n - i - j) + b[k] * i + cc[k] * j) / n for k in range(3)))

        for i in range(n):
            for j in range(n - i):
                tris.append((P(i, j), P(i + 1, j), P(i, j + 1)))
                if i + j + 2 <= n:
                    tris.append((P(i + 1, j), P(i + 1, j + 1), P(i, j + 1)))
    rng = random.Random(seed)
    h = 1.5 / n
    out = []
    for p in pos:
        l = math.sqrt(sum(x * x for x in p))
        p = [x / l + 0.3 * h * rng.uniform(-1, 1) for x in p]
        l = math.sqrt(sum(x * x for x in p))
        x, y, z = (v / l for v in p)
        r = 1.0 + 0.25 * math.sin(3 * x + 1) * math.cos(2 * y) + 0.15 * math.sin(4 * z + 2 * x)
        out.append((r * x, r * y, r * z))
    return out, tris


def extremes(pos):
    lo = [min(p[k] for p in pos) for k in range(3)]
    hi = [max(p[k] for p in pos) for k in range(3)]
    ctr = [(lo[k] + hi[k]) / 2 for k in range(3)]
    res = []
    for k in range(3):
        for s in (1, -1):
            res.append(list(max(pos, key=lambda p: s * (p[k] - ctr[k]))))
    return res


def main():
    if sys.argv[1] == "blob":  # blob N SEED OUT.obj
        n, seed, out = int(sys.argv[2]), int(sys.argv[3]), sys.argv[4]
        pos, tris = blob(n, seed)
        with open(out, "w") as f:
            f.write("".join("v %.9g %.9g %.9g\n" % p for p in pos))
            f.write("".join("f %d %d %d\n" % (t[0] + 1, t[1] + 1, t[2] + 1) for t in tris))
    elif sys.argv[1] == "net":  # net A.obj B.obj OUT.json
        def read(path):
            return [tuple(map(float, l.split()[1:4])) for l in open(path) if l.startswith("v ")]
        ea, eb = extremes(read(sys.argv[2])), extremes(read(sys.argv[3]))
        doc = {"features": [{"a": x, "b": y} for x, y in zip(ea, eb)],
               "chains": [[0, 2], [0, 3], [0, 4], [0, 5], [1, 2], [1, 3], [1, 4], [1, 5], [2, 4], [2, 5], [3, 4], [3, 5]]}
        with open(sys.argv[4], "w") as f:
            json.dump(doc, f)


if __name__ == "__main__":
    main()
