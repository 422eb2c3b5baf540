"""Benchmark of the server on loopback, against a baseline measured in the same run.

- Step latency over HTTP for a dry session (goal p50 < 2 ms, p99 < 10 ms), and the
  latency of GET /api/health, the floor of an HTTP round trip here.
- 50 concurrent dry sessions stepped by 50 clients: throughput and errors.
- Sim session creation (goal < 2 s) and camera frame latency.

Starts its own `roboflow serve` on a free loopback port. Run with `make bench` or
`.venv/bin/python bench/server.py`.
"""

from __future__ import annotations

import argparse
import asyncio
import shutil
import statistics
import tempfile
import time
from pathlib import Path

import httpx
import numpy as np
from report import Row, print_table  # bench/report.py

from roboflow.server.local import LocalServer

ROOT = Path(__file__).resolve().parent.parent


def latencies(client: httpx.Client, method: str, path: str, n: int) -> list[float]:
    out = []
    for _ in range(n):
        t0 = time.perf_counter()
        r = client.request(method, path)
        out.append((time.perf_counter() - t0) * 1e3)
        r.raise_for_status()
    return out


DRY = {"program": "blocks_into_box", "world": {"kind": "dry"}, "max_steps": 1_000_000}


class RawClient:
    """A minimal HTTP/1.1 keep-alive client on asyncio streams: a load generator that
    costs far less CPU than a general client, so the figures measure the server."""

    def __init__(self, host: str, port: int) -> None:
        self.host, self.port = host, port

    async def __aenter__(self) -> RawClient:
        self.reader, self.writer = await asyncio.open_connection(self.host, self.port)
        return self

    async def __aexit__(self, *exc: object) -> None:
        self.writer.close()

    async def request(self, method: str, path: str, body: bytes = b"") -> tuple[int, bytes]:
        head = (f"{method} {path} HTTP/1.1\r\nHost: {self.host}\r\n"
                f"Content-Type: application/json\r\nContent-Length: {len(body)}\r\n\r\n")
        self.writer.write(head.encode() + body)
        status_line = await self.reader.readline()
        length = 0
        while (line := await self.reader.readline()) not in (b"\r\n", b""):
            name, _, value = line.decode().partition(":")
            if name.lower() == "content-length":
                length = int(value)
        data = await self.reader.readexactly(length) if length else b""
        return int(status_line.split()[1]), data


async def concurrent(url: str, clients: int, steps: int) -> tuple[float, int]:
    import json as _json

    host, port = url.removeprefix("http://").split(":")
    errors = 0

    async def one() -> None:
        nonlocal errors
        async with RawClient(host, int(port)) as c:
            status, data = await c.request("POST", "/api/sessions", _json.dumps(DRY).encode())
            if status != 201:
                errors += 1
                return
            sid = _json.loads(data)["id"]
            for _ in range(steps):
                status, _ = await c.request("POST", f"/api/sessions/{sid}/step")
                errors += status != 200
            await c.request("DELETE", f"/api/sessions/{sid}")

    t0 = time.perf_counter()
    await asyncio.gather(*(one() for _ in range(clients)))
    return clients * steps / (time.perf_counter() - t0), errors


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--steps", type=int, default=2000, help="sequential steps timed")
    parser.add_argument("--clients", type=int, default=50)
    parser.add_argument("--client-steps", type=int, default=100)
    parser.add_argument("--frames", type=int, default=20)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        programs = Path(tmp) / "programs"
        shutil.copytree(ROOT / "programs", programs)
        with LocalServer(programs, "--max-sessions", "80") as url, \
                httpx.Client(base_url=url, timeout=60) as c:
            health = latencies(c, "GET", "/api/health", args.steps)
            sid = c.post("/api/sessions", json=DRY).json()["id"]
            steps = latencies(c, "POST", f"/api/sessions/{sid}/step", args.steps)
            throughput, errors = asyncio.run(
                concurrent(url, args.clients, args.client_steps))
            creations = []
            for seed in range(3):
                t0 = time.perf_counter()
                r = c.post("/api/sessions", json={
                    "program": "blocks_into_box",
                    "world": {"kind": "sim", "scene": "blocks", "seed": seed}})
                creations.append(time.perf_counter() - t0)
                r.raise_for_status()
                sim = r.json()["id"]
            frames = latencies(c, "GET", f"/api/sessions/{sim}/camera/head.png", args.frames)

    def pct(xs: list[float], q: float) -> float:
        return float(np.percentile(xs, q))

    rows: list[Row] = [
        ("GET /api/health p50 / p99 (baseline)",
         f"{pct(health, 50):.2f} / {pct(health, 99):.2f} ms", "", None),
        ("dry step over HTTP p50", f"{pct(steps, 50):.2f} ms", "< 2 ms", pct(steps, 50) < 2),
        ("dry step over HTTP p99", f"{pct(steps, 99):.2f} ms", "< 10 ms", pct(steps, 99) < 10),
        ("step p50 / health p50", f"{pct(steps, 50) / pct(health, 50):.2f}", "", None),
        (f"{args.clients} concurrent sessions", f"{throughput:,.0f} steps/s", "no errors",
         errors == 0),
        ("errors", f"{errors}", "0", errors == 0),
        ("sim session creation (median)", f"{statistics.median(creations):.2f} s", "< 2 s",
         statistics.median(creations) < 2),
        ("camera frame 320x240 (median)", f"{statistics.median(frames):.1f} ms", "", None),
    ]
    print_table(rows)


if __name__ == "__main__":
    main()
