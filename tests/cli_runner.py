"""Run the t4t-ar command in a real process, as a user would, and check its one-line errors."""

from __future__ import annotations

import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

SCRIPT = Path(sys.executable).with_name("t4t-ar")


def at_a_terminal() -> None:
    """Run in a child before it starts: Ctrl-C reaches it as it would from a terminal, even when the tests were
    started in the background (where the shell set SIGINT to be ignored, and children inherit that)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def started(args: list[str], text: bool = True) -> subprocess.Popen:
    """`t4t-ar ARGS` started, its output piped, ready to be sent Ctrl-C as a user at a terminal would."""
    return subprocess.Popen([str(SCRIPT), *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=text,
                            preexec_fn=at_a_terminal)


def t4t_ar(*args: str, timeout: float = 600) -> subprocess.CompletedProcess:
    """The finished process of `t4t-ar ARGS`."""
    command = [str(SCRIPT)] if SCRIPT.exists() else [sys.executable, "-m", "t4t_ar"]
    return subprocess.run(command + list(args), capture_output=True, text=True, timeout=timeout)


# Run by a fresh, small Python: a child inherits its parent's peak memory in its rusage (vfork shares the parent's
# pages until exec, and Linux carries the high-water mark across exec), so the test process must not be the parent.
_MEASURED = ("import resource, subprocess, sys; code = subprocess.call(sys.argv[2:]); "
             "open(sys.argv[1], 'w').write(str(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)); "
             "sys.exit(code if code >= 0 else 128 - code)")


def t4t_ar_peak(*args: str, timeout: float = 300) -> tuple[subprocess.CompletedProcess, float]:
    """The finished process of `t4t-ar ARGS` and its peak resident memory in MB, from the kernel's rusage of it."""
    command = ([str(SCRIPT)] if SCRIPT.exists() else [sys.executable, "-m", "t4t_ar"]) + list(args)
    with tempfile.TemporaryDirectory() as folder:
        peak_file = Path(folder) / "peak_kb"
        result = subprocess.run([sys.executable, "-c", _MEASURED, str(peak_file), *command], capture_output=True,
                                text=True, timeout=timeout)
        peak_kb = int(peak_file.read_text())
    return subprocess.CompletedProcess(command, result.returncode, result.stdout, result.stderr), peak_kb / 1024


def assert_user_error(result: subprocess.CompletedProcess, *fragments: str) -> None:
    """Exit status 2 and one line on stderr holding every fragment, no traceback."""
    assert result.returncode == 2, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert "Traceback" not in result.stderr
    for fragment in fragments:
        assert fragment in lines[0]


def interrupted(args: list[str], output: Path, once_bytes: int, wait_s: float = 120) -> subprocess.CompletedProcess:
    """`t4t-ar ARGS` sent Ctrl-C (SIGINT) once `output`, written as NAME.partial.mcap until done, has grown to
    `once_bytes`, as a finished process."""
    command = [str(SCRIPT), *args]
    process = started(args)
    partial = output.with_name(f"{output.stem}.partial{output.suffix}")
    deadline = time.monotonic() + wait_s
    while time.monotonic() < deadline and not any(p.exists() and p.stat().st_size >= once_bytes
                                                  for p in (output, partial)):
        time.sleep(0.2)
    process.send_signal(signal.SIGINT)
    stdout, stderr = process.communicate(timeout=60)
    return subprocess.CompletedProcess(command, process.returncode, stdout, stderr)


def write_foreign_mcap(path: Path) -> None:
    """An MCAP file written by another program (JSON on a /chatter topic), which t4t-ar must refuse in one line."""
    from mcap.writer import Writer

    with open(path, "wb") as file:
        writer = Writer(file)
        writer.start(profile="other", library="someone else")
        schema = writer.register_schema("chatter", "jsonschema", b"{}")
        channel = writer.register_channel("/chatter", "json", schema)
        writer.add_message(channel, log_time=1, publish_time=1, data=b'{"hello": 1}')
        writer.finish()
