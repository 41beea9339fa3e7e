"""Service latency under a bounded load on loopback.

    python benchmarks/bench_serve.py [--requests 5000] [--clients 16] [--workers 1,2]
                                     [--repeat 3] [--client python|wrk] [--client-procs 1]

For each --workers count (side by side in one run: on a small, shared machine
only figures taken together are comparable), starts `dray serve --workers N`
on 127.0.0.1 (shipped models) and warms it up; then, --repeat times, runs the
worker counts in turn (interleaved, so that the machine's noise falls on all
of them alike), each run sending single-trip POST
/v1/predict requests (a complete feature row) from --clients concurrent
keep-alive connections (closed loop: each connection sends its next request
when the answer to the last one is in) and prints p50 / p99 latency, requests
per second, the error count (any status but 200, or a socket error or
timeout) and the CPU time per request of the server and of the client.
Goal (issue 5): p99 <= 10 ms with zero errors at 16 clients.

The load generator runs on the same machine and cores as the server:

* ``--client python`` (default): --client-procs processes, each driving its
  share of the connections with non-blocking raw sockets and a selector (one
  prebuilt request, a minimal response parser); exactly --requests requests.
* ``--client wrk``: wrk (C, event loop; ``apt-get install wrk``) with
  --client-procs threads and a Lua script for the POST body; wrk runs for a
  duration, not a count, so it runs for --wrk-seconds and reports what it did.

Latency is measured by the client from sending a request to having read the
whole answer, so it includes the client's own queueing.
"""

from __future__ import annotations

import argparse
import gc
import http.client
import json
import multiprocessing as mp
import os
import re
import selectors
import shutil
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

WARMUP_REQUESTS = 400


def _cpu_s(pids: list[int]) -> float:
    """User + system CPU seconds of the processes (Linux /proc; NaN elsewhere)."""
    tick, total = os.sysconf("SC_CLK_TCK"), 0.0
    for pid in pids:
        try:
            fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
        except OSError:
            return float("nan")
        total += (int(fields[11]) + int(fields[12])) / tick
    return total


def _tree(pid: int) -> list[int]:
    """pid and its descendants (the uvicorn supervisor and its workers)."""
    kids: dict[int, list[int]] = {}
    for p in Path("/proc").iterdir():
        if p.name.isdigit():
            try:
                ppid = int(p.joinpath("stat").read_text().rsplit(")", 1)[1].split()[1])
            except (OSError, IndexError):
                continue
            kids.setdefault(ppid, []).append(int(p.name))
    out, todo = [], [pid]
    while todo:
        q = todo.pop()
        out.append(q)
        todo += kids.get(q, [])
    return out


def _request_bytes(port: int, body: bytes) -> bytes:
    return (f"POST /v1/predict HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\n"
            f"Content-Type: application/json\r\nContent-Length: {len(body)}\r\n\r\n").encode() + body


_CL = re.compile(rb"\r\ncontent-length:\s*(\d+)", re.I)


def _drive(port: int, req: bytes, counts: list[int], go, out) -> None:
    """One client process: its connections in a selector loop, closed loop per connection."""
    sel = selectors.DefaultSelector()
    conns = []
    for n in counts:
        s = socket.create_connection(("127.0.0.1", port))
        s.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        s.setblocking(False)
        c = {"s": s, "left": n, "buf": b"", "t0": 0.0}
        conns.append(c)
    lat: list[float] = []
    errors = 0
    gc.freeze()  # no collection of the parent's heap (numpy ...) stalls the client mid-run
    gc.disable()
    go.wait()
    c0 = os.times()
    t_start = time.perf_counter()
    open_ = 0
    for c in conns:
        if c["left"] > 0:
            c["t0"] = time.perf_counter()
            c["s"].sendall(req)
            sel.register(c["s"], selectors.EVENT_READ, c)
            open_ += 1
    while open_:
        ev = sel.select(timeout=30)
        if not ev:  # timeout: what is still outstanding counts as errors (never answered)
            break
        for key, _ in ev:
            c = key.data
            try:
                data = c["s"].recv(65536)
            except OSError:
                data = b""
            if not data:  # closed by the server: its outstanding requests are never answered
                sel.unregister(c["s"])
                open_ -= 1
                continue
            buf = c["buf"] + data
            h = buf.find(b"\r\n\r\n")
            if h < 0:
                c["buf"] = buf
                continue
            m = _CL.search(buf, 0, h + 2)
            need = h + 4 + (int(m.group(1)) if m else 0)
            if len(buf) < need:
                c["buf"] = buf
                continue
            t = time.perf_counter()
            lat.append(t - c["t0"])
            if buf[9:12] != b"200":
                errors += 1
            c["buf"] = buf[need:]
            c["left"] -= 1
            if c["left"] > 0:
                c["t0"] = time.perf_counter()
                c["s"].sendall(req)
            else:
                sel.unregister(c["s"])
                open_ -= 1
    t_end = time.perf_counter()
    c1 = os.times()
    for c in conns:
        c["s"].close()
    out.put((lat, errors, t_start, t_end, (c1.user - c0.user) + (c1.system - c0.system)))


def run_python(port: int, body: bytes, requests: int, clients: int, procs: int) -> dict:
    procs = max(1, min(procs, clients))
    per_conn = [requests // clients + (i < requests % clients) for i in range(clients)]
    shares = [per_conn[i::procs] for i in range(procs)]
    ctx = mp.get_context("fork")
    go, out = ctx.Event(), ctx.Queue()
    ps = [ctx.Process(target=_drive, args=(port, _request_bytes(port, body), sh, go, out))
          for sh in shares]
    for p in ps:
        p.start()
    time.sleep(0.5)  # all connected
    go.set()
    res = [out.get(timeout=600) for _ in ps]
    for p in ps:
        p.join()
    lat = np.concatenate([np.array(r[0]) for r in res]) * 1e3
    el = max(r[3] for r in res) - min(r[2] for r in res)
    answered = len(lat)  # latency percentiles are over all answers, errors included
    return {"n": requests, "p50": float(np.median(lat)) if answered else float("nan"),
            "p99": float(np.percentile(lat, 99)) if answered else float("nan"),
            "rps": answered / el, "errors": sum(r[1] for r in res) + requests - answered,
            "seconds": el, "client_cpu": sum(r[4] for r in res),
            "client": f"python, {procs} process(es) x raw sockets + selector"}


_LUA = r"""
wrk.method = "POST"
wrk.headers["Content-Type"] = "application/json"
wrk.body = [==[%s]==]
done = function(summary, latency, requests)
  local e = summary.errors
  io.write(string.format("WRKJSON {\"requests\": %%d, \"us\": %%d, \"p50\": %%d, \"p99\": %%d, " ..
    "\"status\": %%d, \"sock\": %%d}\n", summary.requests, summary.duration,
    latency:percentile(50), latency:percentile(99), e.status,
    e.connect + e.read + e.write + e.timeout))
end
"""


def run_wrk(port: int, body: bytes, seconds: float, clients: int, procs: int) -> dict:
    with tempfile.NamedTemporaryFile("w", suffix=".lua", delete=False) as f:
        f.write(_LUA % body.decode())
    try:
        t = subprocess.run(["wrk", "-t", str(max(1, min(procs, clients))), "-c", str(clients),
                            "-d", f"{seconds:g}s", "--timeout", "10s", "-s", f.name,
                            f"http://127.0.0.1:{port}/v1/predict"],
                           capture_output=True, text=True, check=True)
    finally:
        os.unlink(f.name)
    r = json.loads(t.stdout.split("WRKJSON", 1)[1].splitlines()[0])
    return {"n": r["requests"], "p50": r["p50"] / 1e3, "p99": r["p99"] / 1e3,
            "rps": r["requests"] / (r["us"] / 1e6), "errors": r["status"] + r["sock"],
            "seconds": r["us"] / 1e6, "client_cpu": float("nan"),
            "client": f"wrk, {max(1, min(procs, clients))} thread(s), {seconds:g} s"}


class Server:
    """`dray serve --workers N` on a free port of 127.0.0.1, up and warmed up."""

    def __init__(self, workers: int, clients: int):
        self.workers, self.port = workers, _free_port()
        exe = Path(sys.executable).with_name("dray")
        self.proc = subprocess.Popen([str(exe), "serve", "--port", str(self.port), "--workers",
                                      str(workers)], stdout=subprocess.DEVNULL,
                                     stderr=subprocess.DEVNULL)
        info = None
        for _ in range(600):
            try:
                c = http.client.HTTPConnection("127.0.0.1", self.port, timeout=5)
                c.request("GET", "/v1/models")
                info = json.loads(c.getresponse().read())
                break
            except OSError:
                time.sleep(0.1)
        if info is None:
            self.close()
            raise SystemExit("dray serve did not start")
        card = info["models"][info["default"]["electric"]]
        row = {f["name"]: 0.5 * (f["train_min"] + f["train_max"]) for f in card["features"]}
        self.body = json.dumps({"trips": [{"truck": "electric", "features": row}]}).encode()
        time.sleep(1.0 if workers > 1 else 0.0)  # the other workers load their models too
        run_python(self.port, self.body, WARMUP_REQUESTS, clients, 1)
        self.pids = _tree(self.proc.pid)

    def run(self, args) -> dict:
        cpu0 = _cpu_s(self.pids)
        if args.client == "wrk":
            r = run_wrk(self.port, self.body, args.wrk_seconds, args.clients, args.client_procs)
        else:
            r = run_python(self.port, self.body, args.requests, args.clients, args.client_procs)
        r["server_cpu"] = _cpu_s(self.pids) - cpu0
        r["workers"] = self.workers
        return r

    def close(self) -> None:
        self.proc.terminate()
        self.proc.wait(timeout=30)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--requests", type=int, default=5000)
    ap.add_argument("--clients", type=int, default=16)
    ap.add_argument("--workers", default="1,2", help="comma-separated server worker counts")
    ap.add_argument("--client", choices=["python", "wrk"], default="python")
    ap.add_argument("--client-procs", type=int, default=1,
                    help="client processes (python) or threads (wrk)")
    ap.add_argument("--wrk-seconds", type=float, default=5.0)
    ap.add_argument("--repeat", type=int, default=3, help="runs per worker count")
    args = ap.parse_args()
    if args.client == "wrk" and shutil.which("wrk") is None:
        raise SystemExit("wrk is not installed (apt-get install wrk); use --client python")
    import uvicorn

    impl = []
    for mod, name in (("httptools", "http: httptools"), ("uvloop", "loop: uvloop")):
        try:
            __import__(mod)
            impl.append(name)
        except ImportError:
            impl.append(name.split(":")[0] + ": " + ("h11" if mod == "httptools" else "asyncio"))
    print(f"dray serve (uvicorn {uvicorn.__version__}; "
          f"{', '.join(impl)}) on 127.0.0.1, {os.cpu_count()} CPU cores shared with the client; "
          f"{WARMUP_REQUESTS} warm-up requests first")
    servers: list[Server] = []
    try:
        for w in args.workers.split(","):
            servers.append(Server(int(w), args.clients))
        rows = [[srv.run(args) for srv in servers] for _ in range(args.repeat)]  # interleaved
    finally:
        for srv in servers:
            srv.close()
    print(f"client: {rows[0][0]['client']}, same machine; {args.clients} concurrent keep-alive "
          "connections, closed loop; runs interleaved across the worker counts")
    for k, srv in enumerate(servers):
        for rep, run in enumerate(rows):
            r = run[k]
            print(f"workers {r['workers']} run {rep + 1}: {r['n']} requests: p50 {r['p50']:.2f} ms, "
                  f"p99 {r['p99']:.2f} ms, {r['rps']:.0f} requests/s, {r['errors']} errors; "
                  f"CPU per request: server {r['server_cpu'] / max(r['n'], 1) * 1e6:.0f} us, "
                  f"client {r['client_cpu'] / max(r['n'], 1) * 1e6:.0f} us")
        if args.repeat > 1:
            rs = [run[k] for run in rows]
            print(f"workers {srv.workers} median of {args.repeat} runs: p50 "
                  f"{np.median([r['p50'] for r in rs]):.2f} ms, p99 {np.median([r['p99'] for r in rs]):.2f}"
                  f" ms (worst {max(r['p99'] for r in rs):.2f}), "
                  f"{np.median([r['rps'] for r in rs]):.0f} requests/s, "
                  f"{sum(r['errors'] for r in rs)} errors in all")

if __name__ == "__main__":
    main()
