#!/usr/bin/env python3
"""The web view's two figures (issue 26), on a real crirl_server:

1. `/` with 1000 jobs in the store: time from navigation start until the
   first page of jobs (50 rows, ListJobs pagination) is on screen in headless
   Chromium (index.js records performance.now() then), median and max of
   10 loads; and the JSON API's answer time for a 50-job and a 1000-job page.
2. What the HTTP side adds to a job's wall time while 5 browsers poll it:
   the same dense-solver LQG job run alternately with no poller and with 5
   pollers issuing exactly the page's requests (the list every second, and
   the job page's job + events long poll every second), its wall time
   (end - start of the Job) compared. Pollers are threads, not 5 Chromium
   processes, so that the browsers' own CPU (on users' machines in practice)
   does not count as the server's.

Usage (a Release build; Debian's python3 with selenium):
    PYTHONPATH=build/client/python /usr/bin/python3 bench/web_view_bench.py build
"""
import json
import os
import statistics
import subprocess
import sys
import tempfile
import threading
import time
import urllib.request

import numpy as np


def start_server(build, d, workers):
    out = open(os.path.join(d, "server.out"), "w")
    proc = subprocess.Popen([os.path.join(build, "server", "crirl_server"), "--listen", "127.0.0.1:0",
                             "--http-listen", "127.0.0.1:0", "--store", os.path.join(d, "s.db"),
                             "--workers", str(workers), "--max-queued-jobs", "5000"],
                            stdout=out, stderr=open(os.path.join(d, "server.err"), "w"))
    grpc_address = http_address = ""
    while not grpc_address:
        time.sleep(0.1)
        for line in open(os.path.join(d, "server.out")).read().splitlines():
            if line.startswith("http listening on "):
                http_address = line.split()[-1]
            elif line.startswith("listening on "):
                grpc_address = line.split()[-1]
        if proc.poll() is not None:
            sys.exit("crirl_server failed: " + open(os.path.join(d, "server.err")).read())
    return proc, grpc_address, http_address


def get(http, path):
    with urllib.request.urlopen("http://" + http + path, timeout=60) as r:
        return r.read()


def browser():
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service
    options = webdriver.ChromeOptions()
    for arg in ("--headless=new", "--no-sandbox", "--disable-gpu", "--window-size=1280,1000"):
        options.add_argument(arg)
    options.binary_location = "/usr/bin/chromium"
    return webdriver.Chrome(service=Service("/usr/bin/chromedriver"), options=options)


def list_figure(build, d):
    import crirl
    from selenium.webdriver.support.ui import WebDriverWait
    proc, grpc_address, http = start_server(build, d, workers=2)
    client = crirl.Client(grpc_address)
    # A small finite dataset: 1000 jobs on it finish in seconds.
    rng = np.random.default_rng(0)
    states = rng.integers(0, 5, 400)
    actions = rng.integers(0, 3, 400)
    info = client.upload_arrays(states, actions, episode_lengths=[20] * 20, num_states=5, num_actions=3)
    for i in range(1000):
        client.submit(info.dataset_id, eps=0.1, labels={"i": str(i)})
    while client.jobs(state="QUEUED") or client.jobs(state="RUNNING"):
        time.sleep(0.5)
    api = {}
    for size in (50, 1000):
        times = []
        for _ in range(10):
            t = time.perf_counter()
            body = json.loads(get(http, f"/api/v1/jobs?page_size={size}"))
            times.append(time.perf_counter() - t)
        api[size] = (statistics.median(times), len(body["jobs"]))
    b = browser()
    renders, fetches, scripts = [], [], []
    for _ in range(10):
        b.get("http://" + http + "/")
        WebDriverWait(b, 60).until(lambda x: x.execute_script("return document.body.dataset.renderedMs"))
        rendered = int(b.execute_script("return document.body.dataset.renderedMs"))
        renders.append(rendered)
        # The list's fetch, and the page's own work after it (JSON parse + rows).
        entry = b.execute_script(
            "return performance.getEntriesByType('resource').filter((e) => e.name.includes('/api/v1/jobs'))"
            ".map((e) => [e.startTime, e.responseEnd])[0]")
        fetches.append(entry[1] - entry[0])
        scripts.append(rendered - entry[1])
        rows = b.execute_script("return document.querySelectorAll('#jobs tbody tr').length")
    b.quit()
    proc.terminate()
    proc.wait()
    print(f"list: 1000 jobs in the store, first page of {rows} rows on screen after "
          f"median {statistics.median(renders)} ms, max {max(renders)} ms (10 loads: {renders}); "
          f"of which the /api/v1/jobs fetch median {statistics.median(fetches):.0f} ms and the "
          f"page's parse + render after it median {statistics.median(scripts):.0f} ms; "
          f"load average {os.getloadavg()[0]:.1f}")
    for size, (t, n) in api.items():
        print(f"list: GET /api/v1/jobs?page_size={size}: {n} jobs in median {1000 * t:.1f} ms")


def cpu_seconds(pid):
    """User + system CPU seconds of a process so far (/proc/PID/stat)."""
    fields = open(f"/proc/{pid}/stat").read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def poller(http, job_id, stop, counts):
    after = 0
    while not stop.is_set():
        get(http, "/api/v1/jobs?page_size=50")
        get(http, "/api/v1/jobs/" + job_id)
        events = json.loads(get(http, f"/api/v1/jobs/{job_id}/events?after_sequence={after}"))
        for e in events["events"]:
            after = max(after, int(e["sequence"]))
        counts.append(3)
        stop.wait(1.0)


def overhead_figure(build, d, rounds):
    import crirl
    proc, grpc_address, http = start_server(build, d, workers=1)
    client = crirl.Client(grpc_address)
    lqg = os.path.join(d, "lqg")
    subprocess.run([os.path.join(build, "client", "crirl"), "lqg", "generate", "--dim", "1",
                    "--episodes", "15", "--seed", "2", "--out", lqg], check=True, capture_output=True)
    info = client.upload(os.path.join(lqg, "trajectories.csv"))
    walls = {0: [], 5: []}
    cpus = {0: [], 5: []}
    requests = 0
    for r in range(rounds):
        for pollers in ((0, 5) if r % 2 == 0 else (5, 0)):
            job = client.submit(info.dataset_id, sigma=[1.0], solver="dense", labels={"round": str(r)})
            stop, counts = threading.Event(), []
            threads = [threading.Thread(target=poller, args=(http, job.job_id, stop, counts))
                       for _ in range(pollers)]
            cpu = cpu_seconds(proc.pid)
            for t in threads:
                t.start()
            final = client.watch(job.job_id)
            cpus[pollers].append(cpu_seconds(proc.pid) - cpu)
            stop.set()
            for t in threads:
                t.join()
            requests += sum(counts)
            assert final.state == "SUCCEEDED", final.error_message
            walls[pollers].append((final.end_time - final.start_time).total_seconds())
    # The HTTP side alone: 5 pollers on a finished job, no job running.
    stop, counts = threading.Event(), []
    threads = [threading.Thread(target=poller, args=(http, job.job_id, stop, counts)) for _ in range(5)]
    cpu, t0 = cpu_seconds(proc.pid), time.perf_counter()
    for t in threads:
        t.start()
    time.sleep(20)
    stop.set()
    for t in threads:
        t.join()
    http_cpu = (cpu_seconds(proc.pid) - cpu) / (time.perf_counter() - t0)
    proc.terminate()
    proc.wait()
    base, polled = statistics.median(walls[0]), statistics.median(walls[5])
    print(f"overhead: dense LQG job (15 episodes), {rounds} rounds alternating; wall time median "
          f"{base:.3f} s alone, {polled:.3f} s with 5 pollers ({100 * (polled / base - 1):+.1f} %); "
          f"{requests} HTTP requests served")
    print(f"overhead: alone {sorted(walls[0])}")
    print(f"overhead: polled {sorted(walls[5])}")
    job_cpu = statistics.median(cpus[0])
    # On an idle machine the single-threaded job's wall time is its CPU time:
    # the pollers' CPU over that time, as a share of the job's, bounds what
    # they add to its wall time even if they shared its core.
    print(f"overhead: server CPU per job median {job_cpu:.3f} s alone, "
          f"{statistics.median(cpus[5]):.3f} s polled; 5 pollers on an idle server cost "
          f"{http_cpu:.4f} CPU-s per s ({sum(counts) / 20:.1f} requests/s, "
          f"{1000 * http_cpu / (sum(counts) / 20):.2f} ms CPU per request): at most "
          f"{100 * http_cpu:.2f} % added to a job whose wall time is its CPU time; "
          f"load average {os.getloadavg()[0]:.1f}")


def main():
    build = sys.argv[1] if len(sys.argv) > 1 else "build"
    rounds = int(sys.argv[2]) if len(sys.argv) > 2 else 6
    with tempfile.TemporaryDirectory() as d1:
        list_figure(build, d1)
    with tempfile.TemporaryDirectory() as d2:
        overhead_figure(build, d2, rounds)


if __name__ == "__main__":
    main()
