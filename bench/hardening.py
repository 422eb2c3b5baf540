"""Benchmark of the server's isolation under faults, each against a baseline measured
in the same run:

- A hung simulator: one sim worker is stopped with SIGSTOP while ten camera
  requests wait on it; other sessions are created, stepped and deleted, and
  their latency is compared with the same calls before the stop (goal: p99 <
  100 ms). The hung session must be reported and its worker killed.
- WebSocket fan-out: one dry session runs N steps with 100 watchers, against the
  same run unwatched (goal: at most 2x), while /api/health is polled (goal: p99
  < 50 ms).
- 20 kill -9 rounds during saves: acknowledged saves lost, temporary files left,
  duplicate adjacent versions (goal: 0, 0, 0).

Starts its own `roboflow serve` processes on free loopback ports. Run with
`make bench` or `.venv/bin/python bench/hardening.py`.
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import json
import os
import random
import shutil
import signal
import tempfile
import threading
import time
from pathlib import Path

import httpx
import numpy as np
import websockets
from report import Row, print_table  # bench/report.py

from roboflow.lang import Document, dump_document, parse
from roboflow.server.local import LocalServer
from roboflow.server.store import ProgramStore

ROOT = Path(__file__).resolve().parent.parent
LOOP = 'main { a -> Op(Navigate(location="start"), [a, s]) s -> Success }'
DRY = {"program": "blocks_into_box", "world": {"kind": "dry"}}


def p99(values: list[float]) -> float:
    return float(np.percentile(values, 99))


def session_round(c: httpx.Client) -> float:
    """Create a dry session, step it, read it, delete it: the time in ms."""
    t0 = time.perf_counter()
    sid = c.post("/api/sessions", json=DRY).json()["id"]
    c.post(f"/api/sessions/{sid}/step").raise_for_status()
    c.get(f"/api/sessions/{sid}").raise_for_status()
    c.delete(f"/api/sessions/{sid}").raise_for_status()
    return (time.perf_counter() - t0) * 1e3


def workers_of(pid: int) -> list[int]:
    out = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                ppid = int((entry / "stat").read_text().split(") ")[1].split()[1])
                cmd = (entry / "cmdline").read_bytes().decode(errors="replace")
            except OSError:
                continue
            if ppid == pid and "spawn_main" in cmd and "resource_tracker" not in cmd:
                out.append(int(entry.name))
    return out


def gone(pid: int) -> bool:
    """Whether the process has ended: reaped, or a zombie waiting to be. The server may
    reap it between two reads of /proc, so a file that vanishes means gone too."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().split(") ")[1][0] == "Z"
    except OSError:
        return True


def hung_worker(root: Path, rounds: int) -> list[Row]:
    live = LocalServer(root, "--sim-stall-timeout", "5")
    with live as url, httpx.Client(base_url=url, timeout=60) as c:
        sid = c.post("/api/sessions", json={"world": {"kind": "sim"}}).json()["id"]
        assert live.pid is not None
        (worker,) = workers_of(live.pid)
        before = [session_round(c) for _ in range(rounds)]
        os.kill(worker, signal.SIGSTOP)
        stuck = [threading.Thread(target=lambda: httpx.get(
            f"{url}/api/sessions/{sid}/camera/head.png", timeout=60)) for _ in range(10)]
        for t in stuck:
            t.start()
        t0 = time.perf_counter()
        during, state_ms = [], []
        while time.perf_counter() - t0 < 4.0 or len(during) < rounds:
            during.append(session_round(c))
            s0 = time.perf_counter()
            c.get(f"/api/sessions/{sid}").raise_for_status()
            state_ms.append((time.perf_counter() - s0) * 1e3)
        reported = None
        while time.perf_counter() - t0 < 20:
            state = c.get(f"/api/sessions/{sid}").json()["state"]
            if "error" in state:
                reported = time.perf_counter() - t0
                break
            time.sleep(0.1)
        # the session reports the stall first and kills its worker just after
        waited = time.perf_counter()
        while not (killed := gone(worker)) and time.perf_counter() - waited < 5:
            time.sleep(0.05)
        if not killed:
            with contextlib.suppress(ProcessLookupError):  # ended since
                os.kill(worker, signal.SIGKILL)
        for t in stuck:
            t.join(timeout=60)
    return [
        ("other sessions, p99 before the stop", f"{p99(before):.1f} ms", "baseline", None),
        ("other sessions, p99 with one hung", f"{p99(during):.1f} ms", "< 100 ms",
         p99(during) < 100),
        ("ratio hung / before (p99)", f"{p99(during) / p99(before):.2f}x", "", None),
        ("hung session's state, p99", f"{p99(state_ms):.1f} ms", "< 100 ms",
         p99(state_ms) < 100),
        ("hung worker reported after", f"{reported or float('nan'):.1f} s", "stall timeout 5 s",
         reported is not None),
        ("hung worker killed", str(killed), "True", killed),
    ]


async def _watch(url: str, sid: str, ready: list[int], total: int) -> tuple[int, int]:
    got = dropped = 0
    async with websockets.connect(url.replace("http", "ws") + f"/api/sessions/{sid}/events",
                                  max_size=None) as ws:
        await ws.recv()
        ready[0] += 1
        while True:
            msg = json.loads(await ws.recv())
            if msg["type"] == "steps":
                got += len(msg["records"])
                dropped += msg.get("dropped", 0)
            elif msg["type"] == "state" and msg["data"].get("result"):
                return got, dropped


def _run(c: httpx.Client, sid: str) -> float:
    t0 = time.perf_counter()
    c.post(f"/api/sessions/{sid}/continue").raise_for_status()
    while c.get(f"/api/sessions/{sid}").json()["state"].get("running", True):
        time.sleep(0.01)
    return time.perf_counter() - t0


POLLER = """
import sys, time, json, select, httpx
url, out = sys.argv[1], []
with httpx.Client(base_url=url, timeout=30) as c:
    c.get("/api/health").raise_for_status()
    print("ready", flush=True)
    while not select.select([sys.stdin], [], [], 0)[0]:
        t0 = time.perf_counter()
        c.get("/api/health").raise_for_status()
        out.append((time.perf_counter() - t0) * 1e3)
        time.sleep(0.01)
print(json.dumps(out))
"""


class HealthPoller:
    """/api/health polled every 10 ms from a process of its own, so that the
    watchers' work in this process does not count as the server's latency."""

    def __init__(self, url: str) -> None:
        import subprocess
        import sys

        self.proc = subprocess.Popen([sys.executable, "-c", POLLER, url],
                                     stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
        assert self.proc.stdout is not None
        assert self.proc.stdout.readline().strip() == "ready"

    def stop(self) -> list[float]:
        out, _ = self.proc.communicate("stop\n", timeout=60)
        return list(json.loads(out))


def fan_out(root: Path, watchers: int, steps: int) -> list[Row]:
    with LocalServer(root) as url, httpx.Client(base_url=url, timeout=120) as c:
        c.put("/api/programs/loop", json=dump_document(Document(parse(LOOP), name="loop")))
        body = {"program": "loop", "world": {"kind": "dry"}, "max_steps": steps}
        poller = HealthPoller(url)
        alone = _run(c, c.post("/api/sessions", json=body).json()["id"])
        health_alone = poller.stop()
        sid = c.post("/api/sessions", json=body).json()["id"]

        async def main() -> tuple[float, list[float], list[tuple[int, int]]]:
            ready = [0]
            tasks = [asyncio.create_task(_watch(url, sid, ready, steps))
                     for _ in range(watchers)]
            while ready[0] < watchers:
                await asyncio.sleep(0.05)
            poller = HealthPoller(url)
            watched = await asyncio.to_thread(_run, c, sid)
            health = poller.stop()
            return watched, health, [await t for t in tasks]

        watched, health, seen = asyncio.run(main())
    complete = all(g + d == steps for g, d in seen)
    delivered = sum(g for g, _ in seen) / max(1, len(seen))
    return [
        (f"run of {steps} steps, unwatched", f"{alone:.2f} s", "baseline", None),
        ("/api/health during it, p99", f"{p99(health_alone):.1f} ms", "baseline", None),
        (f"same run, {watchers} watchers", f"{watched:.2f} s", "<= 2x",
         watched <= 2 * alone),
        ("ratio watched / unwatched", f"{watched / alone:.2f}x", "", None),
        (f"/api/health during it, p99 ({len(health)} polls)", f"{p99(health):.1f} ms",
         "< 50 ms", p99(health) < 50),
        ("records per watcher (rest counted)", f"{delivered:.0f} of {steps}", "all counted",
         complete),
    ]


def kill_rounds(root: Path, rounds: int) -> list[Row]:
    doc = dump_document(Document(parse(LOOP), name="p"))
    acknowledged: list[int] = []
    counter = [0]
    rng = random.Random(7)
    for _ in range(rounds):
        live = LocalServer(root)
        with live as url:
            stop = threading.Event()

            def save(url: str = url, stop: threading.Event = stop) -> None:
                with httpx.Client(base_url=url, timeout=5) as c:
                    while not stop.is_set():
                        try:
                            r = c.put("/api/programs/p",
                                      json={**doc, "metadata": {"n": counter[0] + 1}})
                        except httpx.HTTPError:
                            return
                        if r.status_code in (200, 201):
                            counter[0] += 1
                            acknowledged.append(counter[0])

            saver = threading.Thread(target=save)
            before = counter[0]
            saver.start()
            # The kill lands while saves go on: after this round's first acknowledged save
            # (a slow machine may take longer than the random delay to serve one).
            deadline = time.monotonic() + 30
            while counter[0] == before and time.monotonic() < deadline:
                time.sleep(0.01)
            time.sleep(rng.uniform(0.1, 0.6))
            assert live.pid is not None
            os.kill(live.pid, signal.SIGKILL)
            stop.set()
            saver.join(timeout=10)
    left_before = len(list(root.rglob("*.tmp")))
    store = ProgramStore(root)
    texts = [store.version("p", v["version"]).text for v in store.history("p")]
    kept = {json.loads(t)["metadata"]["n"] for t in texts}
    lost = len(set(acknowledged) - kept)
    left = len(list(root.rglob("*.tmp")))
    dupes = sum(a == b for a, b in zip(texts, texts[1:], strict=False))
    return [
        ("kill -9 rounds, saves acknowledged", f"{rounds}, {len(acknowledged)}", "", None),
        ("acknowledged saves lost", str(lost), "0", lost == 0),
        ("temporary files after restart", f"{left} ({left_before} before)", "0", left == 0),
        ("duplicate adjacent versions", str(dupes), "0", dupes == 0),
    ]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=40, help="session rounds per phase")
    parser.add_argument("--watchers", type=int, default=100)
    parser.add_argument("--steps", type=int, default=100_000)
    parser.add_argument("--kills", type=int, default=20)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp) / "programs"
        shutil.copytree(ROOT / "programs", root)
        rows = hung_worker(root, args.rounds)
        rows += fan_out(root, args.watchers, args.steps)
        kills = Path(tmp) / "kills"
        kills.mkdir()
        rows += kill_rounds(kills, args.kills)
    print_table(rows)


if __name__ == "__main__":
    main()
