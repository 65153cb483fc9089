"""The README's Python snippet and client/examples/python_quickstart.py run
as written against a real server, on the data the README generates
(`crirl taxi generate --episodes 50 --eps 0.1`)."""
import os
import re
import shutil
import subprocess
import sys

from conftest import SOURCE_DIR


def readme_snippet():
    text = open(os.path.join(SOURCE_DIR, "README.md"), encoding="utf-8").read()
    blocks = re.findall(r"```python\n(.*?)```", text, re.S)
    assert len(blocks) == 1, "the README has one Python snippet"
    return blocks[0]


def env():
    """The environment with PYTHONPATH made absolute (the snippet runs in
    another directory)."""
    e = dict(os.environ)
    paths = [os.path.abspath(p) for p in e.get("PYTHONPATH", "").split(os.pathsep) if p]
    e["PYTHONPATH"] = os.pathsep.join(paths)
    return e


def test_readme_python_snippet_runs_as_written(tmp_path, taxi, server):
    shutil.copytree(taxi, tmp_path / "taxi")
    code = readme_snippet().replace('"localhost:50051"', repr(server))
    assert code != readme_snippet(), "the snippet connects to localhost:50051"
    p = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, env=env())
    assert p.returncode == 0, p.stderr
    values = [float(x) for x in re.findall(r"-?\d+\.\d+(?:e[-+]?\d+)?", p.stdout)]
    assert len(values) == 2, p.stdout


def test_quickstart_succeeds_on_its_documented_data(taxi, server):
    p = subprocess.run([sys.executable, os.path.join(SOURCE_DIR, "client", "examples", "python_quickstart.py"),
                        str(taxi / "trajectories.csv"), server], capture_output=True, text=True, env=env())
    assert p.returncode == 0, p.stdout + p.stderr
    assert "SUCCEEDED" in p.stdout and "reward table (501, 6)" in p.stdout, p.stdout
    assert "features (501, 40)" in p.stdout
