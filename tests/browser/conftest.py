"""Fixtures of the web view's browser tests (tests/browser, CTest
browser.selenium): a real crirl_server with --auth-tokens-file and
--http-listen on 127.0.0.1:0 (tenants "a" and "b", an admin), Taxi and LQG
data uploaded through the crirl CLI, and headless Chromium driven by
Selenium (Debian's chromium, chromium-driver, python3-selenium).

CTest sets CRIRL_BIN, CRIRL_SERVER and PYTHONPATH (the build tree's Python
package, for the gRPC answers the JSON API is compared with). Run with the
Debian /usr/bin/python3 (its grpc and selenium).
"""
import json
import os
import ssl
import subprocess
import time
import urllib.error
import urllib.request

import pytest

TOKENS = {"a": "token-tenant-a-0123456789", "b": "token-tenant-b-0123456789",
          "admin": "token-admin-000123456789"}


def _binary(var):
    path = os.environ.get(var)
    if not path or not os.access(path, os.X_OK):
        pytest.fail(f"${var} must name the built binary (CTest sets it)")
    return path


class Server:
    """A running crirl_server: `grpc` and `http` addresses, `get` for the API."""

    def __init__(self, grpc_address, http_address, proc, directory, cafile=None):
        self.grpc = grpc_address
        self.http = http_address
        self.proc = proc
        self.dir = directory
        self.cafile = cafile  # set: HTTPS, verified against this certificate

    def url(self, path):
        return ("https://" if self.cafile else "http://") + self.http + path

    def get(self, path, token=None, method="GET"):
        """(status, headers, body bytes) of one HTTP request."""
        request = urllib.request.Request(self.url(path), method=method)
        if token:
            request.add_header("Authorization", "Bearer " + token)
        context = ssl.create_default_context(cafile=self.cafile) if self.cafile else None
        try:
            with urllib.request.urlopen(request, timeout=60, context=context) as r:
                return r.status, dict(r.headers), r.read()
        except urllib.error.HTTPError as e:
            return e.code, dict(e.headers), e.read()

    def json(self, path, token=None):
        status, _, body = self.get(path, token)
        assert status == 200, (path, status, body[:500])
        return json.loads(body)


@pytest.fixture(scope="session")
def crirl_bin():
    return _binary("CRIRL_BIN")


@pytest.fixture(scope="session")
def cli(crirl_bin):
    """cli(*args, token=...) runs the crirl CLI; returns its stdout."""
    def run(*args, token=None):
        env = dict(os.environ)
        if token:
            env["CRIRL_TOKEN"] = token
        p = subprocess.run([crirl_bin, *map(str, args)], capture_output=True, text=True, env=env)
        if p.returncode != 0:
            raise AssertionError(f"crirl {' '.join(map(str, args))} exited {p.returncode}:\n{p.stderr}")
        return p.stdout
    return run


def start_server(d, *flags):
    binary = _binary("CRIRL_SERVER")
    (d / "tokens").write_text(f"{TOKENS['a']} a\n{TOKENS['b']} b\n{TOKENS['admin']} ops admin\n")
    os.chmod(d / "tokens", 0o600)
    out = open(d / "server.out", "w")
    err = open(d / "server.err", "w")
    proc = subprocess.Popen([binary, "--listen", "127.0.0.1:0", "--http-listen", "127.0.0.1:0",
                             "--store", str(d / "crirl.db"), "--workers", "1",
                             "--auth-tokens-file", str(d / "tokens"), *flags], stdout=out, stderr=err)
    grpc_address = http_address = ""
    for _ in range(300):
        text = (d / "server.out").read_text()
        if "\nlistening on " in "\n" + text:
            for line in text.splitlines():
                if line.startswith("http listening on "):
                    http_address = line.split()[-1]
                elif line.startswith("listening on "):
                    grpc_address = line.split()[-1]
            break
        if proc.poll() is not None:
            break
        time.sleep(0.1)
    if not grpc_address or not http_address:
        proc.kill()
        pytest.fail("crirl_server did not report its addresses: " + (d / "server.err").read_text())
    tls = "--tls-cert" in flags
    return Server(grpc_address, http_address, proc, d, cafile=str(d / "cert.pem") if tls else None)


def stop_server(server):
    proc, d = server.proc, server.dir
    proc.terminate()
    assert proc.wait(timeout=60) == 0, (d / "server.err").read_text()[-2000:]
    log = (d / "server.err").read_text()
    for token in TOKENS.values():
        assert token not in log, "a token reached the server's log"


@pytest.fixture(scope="session")
def server(tmp_path_factory):
    s = start_server(tmp_path_factory.mktemp("server"))
    yield s
    stop_server(s)


@pytest.fixture(scope="session")
def tls_server(tmp_path_factory):
    """A server with --tls-cert: gRPC and the web view on the same certificate."""
    d = tmp_path_factory.mktemp("tls")
    subprocess.run(["openssl", "req", "-x509", "-newkey", "rsa:2048", "-nodes", "-days", "1",
                    "-subj", "/CN=localhost", "-addext", "subjectAltName=IP:127.0.0.1,DNS:localhost",
                    "-keyout", str(d / "key.pem"), "-out", str(d / "cert.pem")],
                   check=True, capture_output=True)
    s = start_server(d, "--tls-cert", str(d / "cert.pem"), "--tls-key", str(d / "key.pem"))
    yield s
    stop_server(s)


@pytest.fixture(scope="session")
def taxi(tmp_path_factory, cli):
    d = tmp_path_factory.mktemp("taxi")
    cli("taxi", "generate", "--episodes", 100, "--eps", 0.1, "--seed", 1, "--out", d)
    return d


@pytest.fixture(scope="session")
def taxi_dataset(server, cli, taxi):
    """Tenant a's Taxi dataset id."""
    return cli("upload", "--server", server.grpc, "--quiet", "--trajectories", taxi / "trajectories.csv",
               "--features", taxi / "features.csv", "--num-states", 501, "--num-actions", 6,
               "--absorbing-state", 500, token=TOKENS["a"]).strip()


@pytest.fixture(scope="session")
def lqg_dataset(server, cli, tmp_path_factory):
    """Tenant a's LQG dataset id (15 episodes: a dense-solver job on it takes seconds)."""
    d = tmp_path_factory.mktemp("lqg")
    cli("lqg", "generate", "--dim", 1, "--episodes", 15, "--seed", 2, "--out", d)
    return cli("upload", "--server", server.grpc, "--quiet", "--trajectories", d / "trajectories.csv",
               token=TOKENS["a"]).strip()


def submit(cli, server, dataset, *flags, token=TOKENS["a"]):
    return cli("submit", "--server", server.grpc, "--dataset", dataset, *flags, token=token).strip()


def wait_job(server, job_id, token=TOKENS["a"]):
    """The job once final, read through the JSON API (no timing assertion)."""
    while True:
        job = server.json("/api/v1/jobs/" + job_id, token)
        if job["state"] in ("JOB_STATE_SUCCEEDED", "JOB_STATE_FAILED", "JOB_STATE_CANCELLED"):
            return job
        time.sleep(0.1)


@pytest.fixture(scope="session")
def taxi_job(server, cli, taxi_dataset):
    """A SUCCEEDED Taxi job of tenant a whose label holds a script tag."""
    job_id = submit(cli, server, taxi_dataset, "--eps", 0.1, "--seed", 7,
                    "--label", "note=<script>window.__injected = 1</script><img src=x onerror=alert(1)>")
    assert wait_job(server, job_id)["state"] == "JOB_STATE_SUCCEEDED"
    return job_id


@pytest.fixture(scope="session")
def browser():
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service
    options = webdriver.ChromeOptions()
    # The HTTPS test's certificate is self-signed (its fingerprint is checked
    # with Python's ssl against the file).
    for arg in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
                "--window-size=1280,1000", "--ignore-certificate-errors"):
        options.add_argument(arg)
    options.binary_location = "/usr/bin/chromium"
    driver = webdriver.Chrome(service=Service("/usr/bin/chromedriver"), options=options)
    yield driver
    driver.quit()


def sign_in(browser, server, path, token):
    """Opens `path` in a fresh tab state and answers the login prompt."""
    from selenium.webdriver.common.by import By
    from selenium.webdriver.support import expected_conditions as ec
    from selenium.webdriver.support.ui import WebDriverWait
    browser.get(server.url("/static/app.css"))  # same origin, no page script
    browser.execute_script("sessionStorage.clear()")
    browser.get(server.url(path))
    WebDriverWait(browser, 30).until(ec.visibility_of_element_located((By.ID, "token")))
    browser.find_element(By.ID, "token").send_keys(token)
    browser.find_element(By.CSS_SELECTOR, "#login button").click()
    WebDriverWait(browser, 30).until(ec.invisibility_of_element_located((By.ID, "login")))
