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
import tempfile
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

__all__ = ["Server", "annotate_server", "request", "start_participant_page"]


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


def start_participant_page(
    cmd: list[str], *, timeout: float = 120.0
) -> tuple[subprocess.Popen[str], str]:
    """Start ``cmd``, a replay that serves the participant's page (``--reward web`` or
    ``--live``); return its process and the page's link once it has printed it.

    Its error output goes to a temporary file (a pipe nobody reads could fill and block it).

    Raises:
        AssertionError: it stopped, or printed no link within ``timeout`` seconds (with what
            it said on its error output).
    """
    # The child keeps its own descriptor of the (unlinked) file once this one is closed.
    with tempfile.TemporaryFile("w+") as err:
        proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=err, text=True)
        lines: queue.Queue[str] = queue.Queue()
        threading.Thread(target=_lines, args=(proc, lines), daemon=True).start()
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline and proc.poll() is None:
            try:
                line = lines.get(timeout=0.5)
            except queue.Empty:
                continue
            if m := re.match(r"the participant's page: (\S+)", line):
                return proc, m[1]
        stopped = proc.poll() is not None
        proc.kill()
        proc.wait()
        err.seek(0)
        said = err.read()[-2000:]
    what = "stopped before serving its page" if stopped else f"printed no link in {timeout:g} s"
    raise AssertionError(f"{' '.join(cmd[:6])} ...: {what}; its error output ends:\n{said}")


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
