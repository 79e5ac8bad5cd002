#!/usr/bin/env python3
"""Scaling-out bench (not a timed test; python3 stdlib only).

Starts a throwaway PostgreSQL cluster (tests/server/pg_cluster), one API node (--role api) and
1, 2, 3 worker nodes (--role worker) of polymorphd on one database each round, submits JOBS
spot_dec300 -> blub_dec300 jobs (examples/spot_blub_octahedron.json) and reports jobs per
minute from the first submit to the last job done. Then the failover time: two workers, a job
slowed by --test-frame-delay-ms so it is caught mid-run, its worker killed (-9): the time from
the kill to the job running again on the other worker (lease + sweep interval + backoff) and to
its end.

  tests/bench/pg_scaleout.py [--polymorphd build/release/server/polymorphd] [--jobs 60]
                             [--engine-threads 1] [--lease-seconds 6] [--json FILE]
"""

import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
import urllib.request

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
DATA = os.path.join(ROOT, "..", "shared", "data", "genus0", "small")


def call(port, method, path, body=None, ctype=None):
    req = urllib.request.Request(f"http://127.0.0.1:{port}{path}", data=body, method=method)
    if ctype:
        req.add_header("Content-Type", ctype)
    with urllib.request.urlopen(req, timeout=120) as r:
        return json.loads(r.read() or b"null")


def start_node(exe, tmp, name, url, extra):
    log = open(os.path.join(tmp, name + ".log"), "w")
    p = subprocess.Popen([exe, "--port", "0", "--data-dir", os.path.join(tmp, name), "--database", url,
                          "--node-id", name, "--quiet"] + extra, stdout=subprocess.PIPE, stderr=log, text=True)
    line = p.stdout.readline()
    port = int(line.split("127.0.0.1:")[1].split("/")[0])
    return p, port


def stop(procs):
    for p in procs:
        if p.poll() is None:
            p.send_signal(signal.SIGTERM)
    for p in procs:
        try:
            p.wait(timeout=30)
        except subprocess.TimeoutExpired:
            p.kill()


def new_database(base_url, name):
    subprocess.run(["psql", "-q", base_url, "-c", f"CREATE DATABASE {name} STRATEGY FILE_COPY"], check=True)
    path = base_url.find("/", base_url.find("://") + 3)
    q = base_url.find("?", path)
    return base_url[: path + 1] + name + (base_url[q:] if q >= 0 else "")


def upload_pair(port):
    ids = []
    for f in ("spot_dec300.obj", "blub_dec300.obj"):
        with open(os.path.join(DATA, f), "rb") as fh:
            ids.append(call(port, "POST", "/api/v1/meshes?name=" + f, fh.read(), "model/obj")["id"])
    return ids


def wait_done(port, ids, timeout=900):
    t_end = time.time() + timeout
    while time.time() < t_end:
        states = [call(port, "GET", "/api/v1/jobs/" + i)["state"] for i in ids]
        if all(s not in ("queued", "running") for s in states):
            return states
        time.sleep(0.1)
    raise RuntimeError("jobs did not end")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--polymorphd", default=os.path.join(ROOT, "build", "release", "server", "polymorphd"))
    ap.add_argument("--jobs", type=int, default=60)
    ap.add_argument("--engine-threads", type=int, default=1)
    ap.add_argument("--lease-seconds", type=int, default=6)
    ap.add_argument("--json")
    a = ap.parse_args()
    features = json.load(open(os.path.join(ROOT, "examples", "spot_blub_octahedron.json")))
    out = {"jobs": a.jobs, "engine_threads": a.engine_threads, "cpus": os.cpu_count(), "throughput": [], "failover": None}
    with tempfile.TemporaryDirectory() as tmp:
        state = os.path.join(tmp, "cluster")
        subprocess.run([os.path.join(ROOT, "tests", "server", "pg_cluster"), "start", state], check=True, stdout=subprocess.DEVNULL)
        try:
            base = open(os.path.join(state, "url")).read().strip()
            common = ["--engine-threads", str(a.engine_threads), "--max-queued-jobs", "10000", "--max-jobs-per-client", "10000",
                      "--lease-seconds", str(a.lease_seconds)]
            for workers in (1, 2, 3):
                url = new_database(base, f"bench_{workers}")
                procs = []
                api, port = start_node(a.polymorphd, tmp, f"api{workers}", url, common + ["--role", "api"])
                procs.append(api)
                for k in range(workers):
                    procs.append(start_node(a.polymorphd, tmp, f"w{workers}_{k}", url, common + ["--role", "worker", "--job-workers", "1"])[0])
                try:
                    mesh_a, mesh_b = upload_pair(port)
                    body = json.dumps({"mesh_a": mesh_a, "mesh_b": mesh_b, "features": features}).encode()
                    t0 = time.time()
                    ids = [call(port, "POST", "/api/v1/jobs", body, "application/json")["id"] for _ in range(a.jobs)]
                    states = wait_done(port, ids)
                    dt = time.time() - t0
                    per_min = a.jobs / dt * 60
                    out["throughput"].append({"workers": workers, "seconds": round(dt, 2), "jobs_per_minute": round(per_min, 1),
                                              "done": states.count("done")})
                    print(f"{workers} worker process(es): {a.jobs} jobs in {dt:.1f} s = {per_min:.0f} jobs/min ({states.count('done')} done)")
                finally:
                    stop(procs)
            # Failover: kill the worker that runs a job; time until another worker has finished it.
            url = new_database(base, "bench_failover")
            slow = common + ["--role", "worker", "--job-workers", "1", "--test-frame-delay-ms", "500", "--stream-batch-points", "0"]
            api, port = start_node(a.polymorphd, tmp, "apif", url, common + ["--role", "api"])
            w = [start_node(a.polymorphd, tmp, f"wf{k}", url, slow)[0] for k in range(2)]
            try:
                mesh_a, mesh_b = upload_pair(port)
                body = json.dumps({"mesh_a": mesh_a, "mesh_b": mesh_b, "features": features}).encode()
                jid = call(port, "POST", "/api/v1/jobs", body, "application/json")["id"]
                while True:
                    j = call(port, "GET", "/api/v1/jobs/" + jid)
                    if j["state"] == "running" and j.get("node"):
                        break
                    time.sleep(0.02)
                victim = w[int(j["node"][2:])]
                t_kill = time.time()
                victim.kill()
                victim.wait()
                while call(port, "GET", "/api/v1/jobs/" + jid)["attempts"] < 2:
                    time.sleep(0.02)
                taken = time.time() - t_kill
                wait_done(port, [jid])
                dt = time.time() - t_kill
                j = call(port, "GET", "/api/v1/jobs/" + jid)
                out["failover"] = {"taken_over_s": round(taken, 2), "done_s": round(dt, 2), "lease_seconds": a.lease_seconds,
                                   "attempts": j["attempts"], "node": j.get("node"), "state": j["state"]}
                print(f"failover: worker killed mid-job -> running again on {j.get('node')} after {taken:.1f} s, "
                      f"{j['state']} after {dt:.1f} s (lease {a.lease_seconds} s; the rerun is slowed by --test-frame-delay-ms 500)")
            finally:
                stop([api] + w)
        finally:
            subprocess.run([os.path.join(ROOT, "tests", "server", "pg_cluster"), "stop", state], check=False)
    if a.json:
        json.dump(out, open(a.json, "w"), indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
