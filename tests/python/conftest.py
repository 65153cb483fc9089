"""Fixtures of the crirl Python package's pytest suite (tests/python).

The suite runs against the real binaries of a build: CRIRL_BIN (the crirl
CLI) and CRIRL_SERVER (crirl_server), with PYTHONPATH at the build tree's
package (build/client/python); CTest sets all three (tests/CMakeLists.txt,
test python.pytest). `server` starts one crirl_server on 127.0.0.1:0 for the
session; `work` is a per-test temporary directory.
"""
import os
import subprocess
import time

import pytest

SOURCE_DIR = os.environ.get("CRIRL_SOURCE_DIR",
                            os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..")))


def _binary(var):
    path = os.environ.get(var)
    if not path or not os.access(path, os.X_OK):
        pytest.fail(f"${var} must name the built binary (CTest sets it)")
    return path


@pytest.fixture(scope="session")
def crirl_bin():
    """Path of the crirl CLI."""
    return _binary("CRIRL_BIN")


@pytest.fixture(scope="session")
def cli(crirl_bin):
    """cli(*args, check=True) runs the crirl CLI; returns CompletedProcess."""
    def run(*args, check=True, cwd=None):
        p = subprocess.run([crirl_bin, *map(str, args)], capture_output=True, text=True, cwd=cwd)
        if check and p.returncode != 0:
            raise AssertionError(f"crirl {' '.join(map(str, args))} exited {p.returncode}:\n{p.stderr}")
        return p
    return run


@pytest.fixture(scope="session")
def server(tmp_path_factory):
    """HOST:PORT of a crirl_server started for the session (SIGTERM at the end)."""
    binary = _binary("CRIRL_SERVER")
    d = tmp_path_factory.mktemp("server")
    out = open(d / "server.out", "w")
    err = open(d / "server.err", "w")
    proc = subprocess.Popen([binary, "--listen", "127.0.0.1:0", "--store", str(d / "crirl.db"), "--workers", "1"],
                            stdout=out, stderr=err)
    address = ""
    for _ in range(300):
        text = (d / "server.out").read_text()
        if "listening on " in text:
            address = text.split("listening on ", 1)[1].split()[0]
            break
        if proc.poll() is not None:
            break
        time.sleep(0.1)
    if not address:
        proc.kill()
        pytest.fail("crirl_server did not report its address: " + (d / "server.err").read_text())
    yield address
    proc.terminate()
    assert proc.wait(timeout=60) == 0, (d / "server.err").read_text()[-2000:]


@pytest.fixture
def client(server):
    """A crirl.Client connected to the session's server."""
    import crirl
    c = crirl.Client(server, timeout=60)
    c.wait_ready()
    yield c
    c.close()


@pytest.fixture(scope="session")
def taxi(tmp_path_factory, cli):
    """crirl taxi generate --episodes 50 --eps 0.1 (the quickstart's data): the directory."""
    d = tmp_path_factory.mktemp("taxi")
    cli("taxi", "generate", "--episodes", 50, "--eps", 0.1, "--out", d)
    return d


@pytest.fixture(scope="session")
def lqg(tmp_path_factory, cli):
    """crirl lqg generate --dim 1 --episodes 20: the directory."""
    d = tmp_path_factory.mktemp("lqg")
    cli("lqg", "generate", "--dim", 1, "--episodes", 20, "--out", d)
    return d
