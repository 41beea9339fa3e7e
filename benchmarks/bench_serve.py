"""Service latency under a bounded load on loopback.

    python benchmarks/bench_serve.py [--requests 5000] [--clients 16]

Starts `dray serve` on 127.0.0.1 (shipped models), sends --requests single-trip
POST /v1/predict requests (a complete feature row) from --clients concurrent
keep-alive connections, and prints p50 / p99 latency, requests per second and
the error count.  Goal (issue 5): p99 <= 10 ms with zero errors.
"""

from __future__ import annotations

import argparse
import http.client
import json
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--requests", type=int, default=5000)
    ap.add_argument("--clients", type=int, default=16)
    args = ap.parse_args()
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    exe = Path(sys.executable).with_name("dray")
    proc = subprocess.Popen([str(exe), "serve", "--port", str(port)], stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    try:
        for _ in range(300):
            try:
                c = http.client.HTTPConnection("127.0.0.1", port, timeout=5)
                c.request("GET", "/v1/models")
                info = json.loads(c.getresponse().read())
                break
            except OSError:
                time.sleep(0.1)
        card = info["models"][info["default"]["electric"]]
        row = {f["name"]: 0.5 * (f["train_min"] + f["train_max"]) for f in card["features"]}
        body = json.dumps({"trips": [{"truck": "electric", "features": row}]})
        lat: list[float] = []
        errors = [0]
        lock = threading.Lock()
        per = args.requests // args.clients

        def client():
            conn = http.client.HTTPConnection("127.0.0.1", port, timeout=30)
            mine = []
            for _ in range(per):
                t0 = time.perf_counter()
                conn.request("POST", "/v1/predict", body, {"Content-Type": "application/json"})
                r = conn.getresponse()
                r.read()
                mine.append(time.perf_counter() - t0)
                if r.status != 200:
                    with lock:
                        errors[0] += 1
            with lock:
                lat.extend(mine)

        threads = [threading.Thread(target=client) for _ in range(args.clients)]
        t0 = time.perf_counter()
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        el = time.perf_counter() - t0
        a = np.array(lat) * 1e3
        print(f"{len(a)} requests, {args.clients} concurrent clients: p50 {np.median(a):.2f} ms, "
              f"p99 {np.percentile(a, 99):.2f} ms, {len(a) / el:.0f} requests/s, "
              f"{errors[0]} errors")
    finally:
        proc.terminate()
        proc.wait(timeout=30)


if __name__ == "__main__":
    main()
