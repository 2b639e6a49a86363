"""A real ``nicosim annotate`` server in its own process, on 127.0.0.1 and a free port."""

from __future__ import annotations

import contextlib
import http.client
import json
import queue
import re
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

__all__ = ["Server", "annotate_server", "request"]


@dataclass
class Server:
    """A running server: its process, base URL, admin URL and the links it printed."""

    proc: subprocess.Popen[str]
    base: str
    admin: str
    links: dict[str, str] = field(default_factory=dict)
    """Annotator label -> token."""
    output: list[str] = field(default_factory=list)

    @property
    def port(self) -> int:
        return int(self.base.rsplit(":", 1)[1])

    def kill(self) -> None:
        """SIGKILL: no chance to clean up."""
        self.proc.send_signal(signal.SIGKILL)
        self.proc.wait(10)


def _lines(proc: subprocess.Popen[str], into: queue.Queue[str]) -> None:
    assert proc.stdout is not None
    for line in proc.stdout:
        into.put(line.rstrip("\n"))


@contextlib.contextmanager
def annotate_server(out: Path, *args: str, timeout: float = 120.0) -> Iterator[Server]:
    """Start ``nicosim annotate OUT --port 0 ARGS``; stop it (SIGTERM) at the end."""
    cmd = [sys.executable, "-m", "nicosim.cli", "annotate", str(out), "--port", "0", "--quiet"]
    proc = subprocess.Popen(
        [*cmd, *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    lines: queue.Queue[str] = queue.Queue()
    threading.Thread(target=_lines, args=(proc, lines), daemon=True).start()
    server = None
    try:
        links, seen, admin = {}, [], ""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            try:
                line = lines.get(timeout=0.2)
            except queue.Empty:
                if proc.poll() is not None:
                    break
                continue
            seen.append(line)
            if m := re.fullmatch(r"(A\d+) (http://\S+)/a/(\S+)", line):
                links[m[1]] = m[3]
            elif line.startswith("admin"):
                admin = line.rsplit(" ", 1)[1]
            elif m := re.match(r"serving the study of .* on (http://\S+)", line):
                server = Server(proc, m[1], admin, links, seen)
                break
        if server is None:
            proc.kill()
            err = proc.stderr.read() if proc.stderr else ""
            raise AssertionError(f"the server did not start: {seen} {err}")
        yield server
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGTERM)
            try:
                proc.wait(15)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()


def request(
    base: str,
    method: str,
    path: str,
    body: bytes | str | dict[str, Any] | None = None,
    headers: dict[str, str] | None = None,
) -> tuple[int, dict[str, str], bytes]:
    """One raw HTTP request (``path`` sent as given, ``..`` and ``%2F`` included)."""
    host, port = base.removeprefix("http://").rsplit(":", 1)
    conn = http.client.HTTPConnection(host, int(port), timeout=30)
    hdrs = dict(headers or {})
    if isinstance(body, dict):
        body = json.dumps(body)
        hdrs.setdefault("Content-Type", "application/json")
    try:
        conn.request(method, path, body=body, headers=hdrs)
        r = conn.getresponse()
        return r.status, {k.lower(): v for k, v in r.getheaders()}, r.read()
    finally:
        conn.close()
