"""`t4t-ar view` (or `run --view`) as a real process: its URL read from what it prints, stopped by Ctrl-C."""

from __future__ import annotations

import os
import re
import selectors
import signal
import subprocess
import time
from collections.abc import Iterator
from contextlib import contextmanager

from cli_runner import started

VIEWING = re.compile(r"at (http://\S+) \(Ctrl-C to stop\)")
"""The line `view` prints (and `run --view` once the run is done and playback begins)."""
LIVE = re.compile(r"watching the run live at (http://\S+)")


class ViewerProcess:
    """A running viewer process: what it printed so far, `wait_for(pattern)`, and `stop()` (Ctrl-C)."""

    def __init__(self, args: list[str]) -> None:
        self.process = started(args, text=False)
        self.output = {"stdout": "", "stderr": ""}
        self._selector = selectors.DefaultSelector()
        self._selector.register(self.process.stdout, selectors.EVENT_READ, "stdout")
        self._selector.register(self.process.stderr, selectors.EVENT_READ, "stderr")

    @property
    def stdout(self) -> str:
        return self.output["stdout"]

    @property
    def stderr(self) -> str:
        return self.output["stderr"]

    def wait_for(self, pattern: re.Pattern, wait_s: float = 90) -> str:
        """The URL in the first line (stdout or stderr) matching `pattern`, with 127.0.0.1 for localhost."""
        deadline = time.monotonic() + wait_s
        while time.monotonic() < deadline:
            for name in self.output:
                match = pattern.search(self.output[name])
                if match:
                    return match.group(1).replace("localhost", "127.0.0.1")
            if not self._read(timeout=0.2) and self.process.poll() is not None:
                break
        self.stop()
        raise AssertionError(f"no line matching {pattern.pattern!r} within {wait_s} s\nstdout: {self.stdout}\n"
                             f"stderr: {self.stderr[-3000:]}")

    def _read(self, timeout: float) -> bool:
        events = self._selector.select(timeout=timeout)
        for key, _ in events:
            # Raw reads: tqdm redraws its bar with carriage returns, so a readline could wait for the run's end.
            self.output[key.data] += os.read(key.fileobj.fileno(), 65536).decode(errors="replace")
        return bool(events)

    def stop(self) -> int:
        """Sends Ctrl-C, waits, and returns the exit status."""
        if self.process.poll() is None:
            self.process.send_signal(signal.SIGINT)
        try:
            out, err = self.process.communicate(timeout=30)
        except subprocess.TimeoutExpired:
            self.process.kill()
            out, err = self.process.communicate()
        self.output["stdout"] += (out or b"").decode(errors="replace")
        self.output["stderr"] += (err or b"").decode(errors="replace")
        return self.process.returncode


@contextmanager
def viewer_process(*args: str, ready: re.Pattern = VIEWING, wait_s: float = 90) -> Iterator[ViewerProcess]:
    """A viewer process whose `url` is the one of the first line matching `ready`, stopped at the block's end."""
    viewer = ViewerProcess(list(args))
    try:
        viewer.url = viewer.wait_for(ready, wait_s)
        yield viewer
    finally:
        viewer.stop()
