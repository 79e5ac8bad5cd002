#!/usr/bin/env python3
"""Load test for polymorphd on loopback (python3 stdlib only: asyncio, no pip).

Starts polymorphd on a free port with a fresh data folder (or attaches to --url), then runs
N concurrent clients for S seconds. Each client keeps one HTTP/1.1 connection and loops over
a mix of requests:
  upload  POST /api/v1/meshes            a small OBJ from ../shared/data (201)
  path    POST /api/v1/meshes/{id}/path  a shortest path between two random vertices (200)
  job     POST /api/v1/jobs              spot -> blub with the example octahedral net (202)
  stream  GET  /api/v1/jobs/{id}/stream  WebSocket: follow a job to its final event (close 1000)
A documented 503 `overloaded` (worker or job queue full, with Retry-After) is counted apart;
anything else unexpected is an error. Reports throughput, p50/p99 latency per kind, errors and
polymorphd's RSS over time (from /proc/PID/status), as text and as JSON (--json FILE).
Exit status 1 when there were errors.

  tests/load/load.py --polymorphd build/release/server/polymorphd --clients 50 --seconds 60
"""

import argparse
import asyncio
import base64
import json
import os
import random
import re
import shutil
import struct
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
KINDS = ("upload", "path", "job", "stream")


class Stats:
    def __init__(self):
        self.lat = {k: [] for k in KINDS}
        self.errors = {k: 0 for k in KINDS}
        self.overloaded = {k: 0 for k in KINDS}
        self.cut = 0  # streams still open at the deadline (not errors)
        self.reconnects = 0  # idle keep-alive connections the server had closed
        self.error_samples = []

    def error(self, kind, what):
        self.errors[kind] += 1
        if len(self.error_samples) < 20:
            self.error_samples.append(f"{kind}: {what}")


class Http:
    """One keep-alive HTTP/1.1 connection (the server always sends Content-Length)."""

    def __init__(self, host, port, token):
        self.host, self.port, self.token = host, port, token
        self.reader = self.writer = None
        self.answered = False
        self.reconnects = 0

    async def connect(self):
        self.reader, self.writer = await asyncio.open_connection(self.host, self.port)

    async def close(self):
        if self.writer:
            self.writer.close()
            try:
                await self.writer.wait_closed()
            except (ConnectionError, OSError):
                pass
        self.reader = self.writer = None

    async def request(self, method, target, body=b"", ctype="application/json"):
        # A kept-alive connection may have been closed by the server while idle (after
        # --request-timeout): like any HTTP client, send again once on a fresh connection when
        # the server closed it before answering.
        reused = self.writer is not None
        try:
            return await self._request(method, target, body, ctype)
        except (ConnectionError, asyncio.IncompleteReadError):
            if not reused or self.answered:
                raise
            await self.close()
            self.reconnects += 1
            return await self._request(method, target, body, ctype)

    async def _request(self, method, target, body, ctype):
        self.answered = False
        if self.writer is None:
            await self.connect()
        head = [f"{method} {target} HTTP/1.1", f"Host: {self.host}:{self.port}", f"Content-Length: {len(body)}"]
        if body:
            head.append(f"Content-Type: {ctype}")
        if self.token:
            head.append(f"Authorization: Bearer {self.token}")
        self.writer.write(("\r\n".join(head) + "\r\n\r\n").encode() + body)
        await self.writer.drain()
        status_line = await self.reader.readline()
        if not status_line:
            raise ConnectionError("server closed the connection")
        self.answered = True
        status = int(status_line.split()[1])
        headers = {}
        while True:
            line = await self.reader.readline()
            if line in (b"\r\n", b"\n", b""):
                break
            k, _, v = line.decode("latin-1").partition(":")
            headers[k.strip().lower()] = v.strip()
        data = await self.reader.readexactly(int(headers.get("content-length", "0")))
        if headers.get("connection", "").lower() == "close":
            await self.close()
        return status, headers, data


async def follow_stream(host, port, token, job_id):
    """WebSocket client: handshake, read every message until the server's close; returns
    (close code, text messages, binary messages)."""
    reader, writer = await asyncio.open_connection(host, port)
    try:
        key = base64.b64encode(os.urandom(16)).decode()
        target = f"/api/v1/jobs/{job_id}/stream" + (f"?access_token={token}" if token else "")
        writer.write((f"GET {target} HTTP/1.1\r\nHost: {host}:{port}\r\nConnection: Upgrade\r\nUpgrade: websocket\r\n"
                      f"Sec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n\r\n").encode())
        await writer.drain()
        status = int((await reader.readline()).split()[1])
        while (await reader.readline()) not in (b"\r\n", b"\n", b""):
            pass
        if status != 101:
            return -status, 0, 0
        texts = binaries = 0
        while True:
            b0, b1 = await reader.readexactly(2)
            opcode, n = b0 & 0x0F, b1 & 0x7F
            if n == 126:
                n = struct.unpack(">H", await reader.readexactly(2))[0]
            elif n == 127:
                n = struct.unpack(">Q", await reader.readexactly(8))[0]
            payload = await reader.readexactly(n)
            if opcode == 0x8:
                code = struct.unpack(">H", payload[:2])[0] if len(payload) >= 2 else 1005
                mask = os.urandom(4)
                echo = payload[:2]
                writer.write(bytes([0x88, 0x80 | len(echo)]) + mask + bytes(c ^ mask[i % 4] for i, c in enumerate(echo)))
                await writer.drain()
                return code, texts, binaries
            if opcode == 0x1:
                texts += 1
            elif opcode == 0x2:
                binaries += 1
            elif opcode == 0x9:  # ping: answer with a masked pong
                mask = os.urandom(4)
                writer.write(bytes([0x8A, 0x80 | len(payload)]) + mask + bytes(c ^ mask[i % 4] for i, c in enumerate(payload)))
                await writer.drain()
    finally:
        writer.close()


async def client(i, args, ctx, stats, deadline):
    rng = random.Random(args.seed * 1000 + i)
    http = Http(ctx["host"], ctx["port"], args.token)
    my_jobs = []
    weights = [args.w_upload, args.w_path, args.w_job, args.w_stream]
    try:
        while time.monotonic() < deadline:
            kind = rng.choices(KINDS, weights)[0]
            t0 = time.monotonic()
            try:
                if kind == "upload":
                    name, body = rng.choice(ctx["uploads"])
                    st, hd, data = await http.request("POST", f"/api/v1/meshes?name={name}", body, "model/obj")
                    ok = st == 201
                elif kind == "path":
                    mid, nv = rng.choice(ctx["path_meshes"])
                    body = json.dumps({"from": rng.randrange(nv), "to": rng.randrange(nv)}).encode()
                    st, hd, data = await http.request("POST", f"/api/v1/meshes/{mid}/path", body)
                    ok = st == 200 and "vertices" in json.loads(data)
                elif kind == "job":
                    st, hd, data = await http.request("POST", "/api/v1/jobs", ctx["job_body"])
                    ok = st == 202
                    if ok:
                        my_jobs.append(json.loads(data)["id"])
                else:
                    job = my_jobs.pop() if my_jobs else ctx["done_job"]
                    remaining = deadline - time.monotonic()
                    try:
                        code, texts, _ = await asyncio.wait_for(
                            follow_stream(ctx["host"], ctx["port"], args.token, job), timeout=max(0.1, remaining))
                    except asyncio.TimeoutError:
                        stats.cut += 1
                        continue
                    st, data = code, b""
                    ok = code == 1000 and texts >= 2  # hello ... final event
                if ok:
                    stats.lat[kind].append((time.monotonic() - t0) * 1000.0)
                elif kind != "stream" and st == 503 and json.loads(data)["error"]["code"] == "overloaded":
                    stats.overloaded[kind] += 1
                    await asyncio.sleep(min(float(hd.get("retry-after", "1")), 0.5) * rng.random())
                else:
                    stats.error(kind, f"status {st}: {data[:200]!r}")
            except (ConnectionError, OSError, asyncio.IncompleteReadError, ValueError, KeyError) as e:
                if time.monotonic() < deadline:
                    stats.error(kind, f"{type(e).__name__}: {e}")
                await http.close()
    finally:
        stats.reconnects += http.reconnects
        await http.close()


def rss_kb(pid):
    try:
        with open(f"/proc/{pid}/status") as f:
            for line in f:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1])
    except OSError:
        return None
    return None


async def sample_rss(pid, samples, t_start, deadline):
    while time.monotonic() < deadline:
        kb = rss_kb(pid)
        if kb is not None:
            samples.append((round(time.monotonic() - t_start, 1), kb))
        await asyncio.sleep(1.0)


async def setup(args, host, port):
    data = args.data
    http = Http(host, port, args.token)
    uploads = []
    for rel in ("genus0/small/spot_dec300.obj", "genus0/small/blub_dec300.obj", "genus0/small/cube.obj",
                "genus1/small/bob_dec300.obj", "genus1/small/torus_16x8.obj"):
        with open(os.path.join(data, rel), "rb") as f:
            uploads.append((os.path.basename(rel).split(".")[0], f.read()))
    ids = {}
    for name, body in uploads:
        st, _, d = await http.request("POST", f"/api/v1/meshes?name={name}", body, "model/obj")
        if st != 201:
            raise SystemExit(f"setup upload of {name} failed: {st} {d[:200]!r}")
        ids[name] = json.loads(d)
    with open(os.path.join(ROOT, "examples/spot_blub_octahedron.json")) as f:
        features = json.load(f)
    job_body = json.dumps({"mesh_a": ids["spot_dec300"]["id"], "mesh_b": ids["blub_dec300"]["id"], "features": features}).encode()
    st, _, d = await http.request("POST", "/api/v1/jobs", job_body)
    if st != 202:
        raise SystemExit(f"setup job failed: {st} {d[:200]!r}")
    job = json.loads(d)["id"]
    for _ in range(1200):
        st, _, d = await http.request("GET", f"/api/v1/jobs/{job}")
        state = json.loads(d)["state"]
        if state == "done":
            break
        if state in ("failed", "canceled"):
            raise SystemExit(f"setup job {state}: {d[:300]!r}")
        await asyncio.sleep(0.1)
    await http.close()
    return {"host": host, "port": port, "uploads": uploads, "job_body": job_body, "done_job": job,
            "path_meshes": [(v["id"], v["vertices"]) for v in ids.values()]}


def pct(xs, p):
    if not xs:
        return float("nan")
    xs = sorted(xs)
    return xs[min(len(xs) - 1, int(round(p / 100.0 * (len(xs) - 1))))]


async def main_async(args):
    proc = None
    tmp = None
    if args.url:
        m = re.match(r"http://([^:/]+):(\d+)", args.url)
        host, port, pid = m.group(1), int(m.group(2)), args.pid
    else:
        tmp = tempfile.mkdtemp(prefix="polymorph-load-")
        cmd = [args.polymorphd, "--port", "0", "--data-dir", os.path.join(tmp, "data"), "--quiet",
               "--max-jobs-per-client", "100000"] + args.server_args
        if args.token:
            cmd += ["--token", args.token]
        proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=open(os.path.join(tmp, "polymorphd.log"), "wb"))
        line = proc.stdout.readline().decode()
        m = re.search(r"http://([\d.]+):(\d+)/", line)
        if not m:
            raise SystemExit(f"polymorphd did not start: {line!r}")
        host, port, pid = m.group(1), int(m.group(2)), proc.pid
    try:
        ctx = await setup(args, host, port)
        stats = Stats()
        rss = []
        t_start = time.monotonic()
        deadline = t_start + args.seconds
        tasks = [asyncio.create_task(client(i, args, ctx, stats, deadline)) for i in range(args.clients)]
        sampler = asyncio.create_task(sample_rss(pid, rss, t_start, deadline)) if pid else None
        await asyncio.gather(*tasks)
        elapsed = time.monotonic() - t_start
        if sampler:
            await sampler
        alive = proc.poll() is None if proc else True
        health = None
        if alive:
            h = Http(host, port, args.token)
            try:
                health = (await h.request("GET", "/healthz"))[0]
            except (ConnectionError, OSError):
                health = None
            await h.close()
    finally:
        if proc:
            proc.terminate()
            try:
                proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                proc.kill()
        if tmp and not args.keep:
            shutil.rmtree(tmp, ignore_errors=True)

    report = {"clients": args.clients, "seconds": round(elapsed, 1), "kinds": {}, "cut_streams": stats.cut,
              "errors_total": sum(stats.errors.values()), "reconnects": stats.reconnects, "overloaded_503_total": sum(stats.overloaded.values()),
              "error_samples": stats.error_samples, "server_alive": alive, "healthz_after": health,
              "rss_kb": rss}
    total_ok = 0
    for k in KINDS:
        lat = stats.lat[k]
        total_ok += len(lat)
        report["kinds"][k] = {"ok": len(lat), "per_s": round(len(lat) / elapsed, 1), "p50_ms": round(pct(lat, 50), 1),
                              "p99_ms": round(pct(lat, 99), 1), "errors": stats.errors[k], "overloaded_503": stats.overloaded[k]}
    report["ok_total"] = total_ok
    report["ok_per_s"] = round(total_ok / elapsed, 1)
    if rss:
        report["rss_mb"] = {"start": round(rss[0][1] / 1024, 1), "max": round(max(r for _, r in rss) / 1024, 1),
                            "end": round(rss[-1][1] / 1024, 1)}

    print(f"polymorphd load: {args.clients} clients for {report['seconds']} s on {host}:{port}")
    print(f"{'kind':8} {'ok':>7} {'per s':>8} {'p50 ms':>9} {'p99 ms':>9} {'errors':>7} {'503':>6}")
    for k in KINDS:
        r = report["kinds"][k]
        print(f"{k:8} {r['ok']:7d} {r['per_s']:8.1f} {r['p50_ms']:9.1f} {r['p99_ms']:9.1f} {r['errors']:7d} {r['overloaded_503']:6d}")
    print(f"total ok {total_ok} ({report['ok_per_s']}/s), errors {report['errors_total']}, documented 503s "
          f"{report['overloaded_503_total']}, streams cut at the deadline {stats.cut}, "
          f"reconnects after an idle close {stats.reconnects}")
    if rss:
        step = max(1, len(rss) // 12)
        print("RSS MB over time: " + ", ".join(f"{t:.0f}s {kb / 1024:.0f}" for t, kb in rss[::step]) +
              f" (start {report['rss_mb']['start']}, max {report['rss_mb']['max']}, end {report['rss_mb']['end']})")
    print(f"server alive after: {alive}, /healthz {health}")
    for s in stats.error_samples:
        print("  error: " + s)
    if args.json:
        with open(args.json, "w") as f:
            json.dump(report, f, indent=1)
    bad = report["errors_total"] > 0 or not alive or health != 200
    if args.min_ok and total_ok < args.min_ok:
        print(f"fewer than {args.min_ok} successful requests")
        bad = True
    return 1 if bad else 0


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--polymorphd", default=os.path.join(ROOT, "build/release/server/polymorphd"))
    p.add_argument("--url", help="attach to a running polymorphd (http://127.0.0.1:8080) instead of starting one")
    p.add_argument("--pid", type=int, help="with --url: polymorphd's pid, for RSS samples")
    p.add_argument("--token", default="")
    p.add_argument("--data", default=os.environ.get("POLYMORPH_SHARED_DATA", os.path.join(ROOT, "../shared/data")))
    p.add_argument("--clients", type=int, default=50)
    p.add_argument("--seconds", type=float, default=60)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--w-upload", type=float, default=2)
    p.add_argument("--w-path", type=float, default=4)
    p.add_argument("--w-job", type=float, default=1)
    p.add_argument("--w-stream", type=float, default=1)
    p.add_argument("--min-ok", type=int, default=0, help="fail unless at least this many requests succeeded")
    p.add_argument("--json", help="write the report here")
    p.add_argument("--keep", action="store_true", help="keep the data folder and log")
    p.add_argument("server_args", nargs="*", help="extra polymorphd flags (after --)")
    args = p.parse_args()
    sys.exit(asyncio.run(main_async(args)))


if __name__ == "__main__":
    main()
