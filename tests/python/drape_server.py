"""A real `drape serve` for the Python tests: started on a free port, stopped with SIGTERM.

The drape binary comes from the DRAPE_BINARY environment variable (set by ctest).
"""
import contextlib
import os
import pathlib
import re
import signal
import subprocess
import sys

REPO = pathlib.Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "protocol" / "python"))
DRAPE = os.environ.get("DRAPE_BINARY", "drape")
if os.sep in DRAPE:
    DRAPE = os.path.abspath(DRAPE)  # the examples run in other directories
PYTHON = "/usr/bin/python3"  # Debian's, which sees python3-websockets and python3-numpy


class Server:
    """A running server: ``url`` (ws://...), ``port``, ``process``; ``stop()`` returns its exit code."""

    def __init__(self, *args):
        self.process = subprocess.Popen(
            [DRAPE, "serve", "--port", "0", "--no-web", *args],
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
        )
        line = self.process.stdout.readline()
        match = re.search(r"http://[\d.]+:(\d+)/", line)
        if not match:
            self.process.kill()
            raise RuntimeError(f"drape serve did not start: {line}{self.process.stdout.read()}")
        self.port = int(match.group(1))
        self.url = f"ws://127.0.0.1:{self.port}/ws"

    def stop(self, timeout=10):
        if self.process.poll() is None:
            self.process.send_signal(signal.SIGTERM)
        code = self.process.wait(timeout)
        self.process.stdout.close()
        return code


@contextlib.contextmanager
def serving(*args):
    server = Server(*args)
    try:
        yield server
    finally:
        server.stop()
