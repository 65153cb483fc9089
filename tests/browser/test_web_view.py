"""The web view in a real browser (headless Chromium + Selenium) against a
real crirl_server: live job list, the job page's reward SVG and a
non-blank screenshot, the login prompt on 401, tenants, a script in a
label shown as text, and the JSON API equal to the gRPC answers."""
import io
import json
import shlex
import subprocess
import urllib.error
import urllib.request

import grpc
import pytest
from google.protobuf import json_format
from selenium.webdriver.common.by import By
from selenium.webdriver.support import expected_conditions as ec
from selenium.webdriver.support.ui import WebDriverWait

from conftest import TOKENS, sign_in, submit, wait_job

A, B, ADMIN = TOKENS["a"], TOKENS["b"], TOKENS["admin"]


def stub(server, token):
    from crirl.v1 import crirl_pb2_grpc
    channel = grpc.insecure_channel(server.grpc)
    return crirl_pb2_grpc.CrIrlStub(channel), [("authorization", "Bearer " + token)]


# The list replaces its rows every second: read a row in one script call.
ROW = """
const row = [...document.querySelectorAll('#jobs tbody tr')].find((r) => r.dataset.jobId === arguments[0]);
if (!row) return null;
return {cells: [...row.cells].map((c) => c.textContent), progress: row.querySelector('progress').value,
        scripts: row.querySelectorAll('script').length, images: row.querySelectorAll('img').length};
"""


def row(browser, job_id):
    return browser.execute_script(ROW, job_id)


def row_state(browser, job_id):
    r = row(browser, job_id)
    return r["cells"][1] if r else None


# ----------------------------------------------------------------- HTTP level

def test_api_without_a_token_is_401_json_and_the_shell_loads(server):
    status, headers, body = server.get("/api/v1/jobs")
    assert status == 401 and headers["WWW-Authenticate"] == "Bearer"
    assert json.loads(body)["code"] == "UNAUTHENTICATED"
    status, _, body = server.get("/api/v1/jobs", token="not-a-token-0000000000")
    assert status == 401 and "not-a-token" not in body.decode()
    for path in ("/", "/jobs/anything", "/static/job.js", "/static/app.css"):
        status, headers, body = server.get(path)
        assert status == 200, path
        csp = headers["Content-Security-Policy"]
        assert "script-src 'self'" in csp and "default-src 'none'" in csp and "unsafe-inline" not in csp
        assert headers["X-Content-Type-Options"] == "nosniff"
    # The HTML shells carry no data and no inline script.
    html = server.get("/")[2].decode()
    assert "<script>" not in html and "job-" not in html
    # Assets revalidate by ETag: 304 and no body while unchanged.
    status, headers, _ = server.get("/static/index.js")
    assert headers["Cache-Control"] == "no-cache" and headers["ETag"].startswith('"')
    request = urllib.request.Request(server.url("/static/index.js"), headers={"If-None-Match": headers["ETag"]})
    with pytest.raises(urllib.error.HTTPError) as not_modified:
        urllib.request.urlopen(request, timeout=60)
    assert not_modified.value.code == 304 and not_modified.value.read() == b""
    assert server.get("/static/missing.js")[0] == 404
    assert server.get("/static/../../etc/passwd")[0] == 404  # no file system behind the pages


def test_errors_map_grpc_codes_to_http(server, taxi_job):
    status, _, body = server.get("/api/v1/jobs?state=DONE", token=A)
    assert status == 400 and json.loads(body)["code"] == "INVALID_ARGUMENT" and "DONE" in body.decode()
    status, _, body = server.get("/api/v1/jobs?colour=red", token=A)
    assert status == 400 and "colour" in body.decode()
    status, _, body = server.get("/api/v1/jobs/job-does-not-exist", token=A)
    assert status == 404 and json.loads(body) == {"code": "NOT_FOUND",
                                                  "message": "job 'job-does-not-exist' not found"}
    assert server.get(f"/api/v1/jobs/{taxi_job}/result?part=everything", token=A)[0] == 400
    assert server.get(f"/api/v1/jobs/{taxi_job}/result?part=model", token=A)[0] == 412
    assert server.get("/api/v1/jobs", token=A, method="POST")[0] == 405
    assert server.get("/api/v1/nothing", token=A)[0] == 404


def test_tenant_b_gets_404_for_a_job_of_a_and_admin_sees_it(server, taxi_job):
    for path in ("", "/events", "/result", "/reward.svg", "/command"):
        status, _, body = server.get(f"/api/v1/jobs/{taxi_job}{path}", token=B)
        assert status == 404, (path, status, body[:200])
    assert taxi_job not in {j["jobId"] for j in server.json("/api/v1/jobs", B).get("jobs", [])}
    assert server.json(f"/api/v1/jobs/{taxi_job}", ADMIN)["tenant"] == "a"


def test_json_api_equals_the_grpc_answers(server, taxi_job, taxi_dataset):
    from crirl.v1 import crirl_pb2 as pb
    s, md = stub(server, A)
    job = pb.Job()
    json_format.Parse(json.dumps(server.json(f"/api/v1/jobs/{taxi_job}", A)), job)
    assert job == s.GetJob(pb.GetJobRequest(job_id=taxi_job), metadata=md)
    jobs = pb.ListJobsResponse()
    json_format.Parse(json.dumps(server.json(f"/api/v1/jobs?state=SUCCEEDED&dataset_id={taxi_dataset}", A)), jobs)
    grpc_jobs = s.ListJobs(pb.ListJobsRequest(state=pb.JOB_STATE_SUCCEEDED, dataset_id=taxi_dataset), metadata=md)
    assert jobs == grpc_jobs and taxi_job in [j.job_id for j in jobs.jobs]
    page = pb.ListJobsResponse()
    json_format.Parse(json.dumps(server.json("/api/v1/jobs?page_size=1", A)), page)
    assert page == s.ListJobs(pb.ListJobsRequest(page_size=1), metadata=md)
    datasets = pb.ListDatasetsResponse()
    json_format.Parse(json.dumps(server.json("/api/v1/datasets", A)), datasets)
    assert datasets == s.ListDatasets(pb.ListDatasetsRequest(), metadata=md)
    assert taxi_dataset in [d.dataset_id for d in datasets.datasets]
    info = pb.DatasetInfo()
    json_format.Parse(json.dumps(server.json(f"/api/v1/datasets/{taxi_dataset}", A)), info)
    assert info == s.GetDataset(pb.GetDatasetRequest(dataset_id=taxi_dataset), metadata=md)
    got = server.json(f"/api/v1/jobs/{taxi_job}/events", A)
    assert got["finished"] is True
    events = [json_format.Parse(json.dumps(e), pb.JobEvent()) for e in got["events"]]
    assert events == list(s.WatchJob(pb.WatchJobRequest(job_id=taxi_job), metadata=md))
    later = server.json(f"/api/v1/jobs/{taxi_job}/events?after_sequence=3", A)["events"]
    assert [int(e["sequence"]) for e in later] == [e.sequence for e in events[3:]]
    chunks = list(s.GetResult(pb.GetResultRequest(job_id=taxi_job), metadata=md))
    result = server.json(f"/api/v1/jobs/{taxi_job}/result", A)
    assert json_format.Parse(json.dumps(result["header"]), pb.ResultHeader()) == chunks[0].header
    rows = [json_format.Parse(json.dumps(r), pb.RewardTableRows()) for r in result["tableRows"]]
    assert rows == [c.table_rows for c in chunks[1:]]


def test_downloads_are_the_files_the_cli_writes(server, cli, taxi_job, tmp_path):
    cli("result", "--server", server.grpc, "--job", taxi_job, "--out", tmp_path / "r.json",
        "--table", tmp_path / "t.csv", token=A)
    cli("plot", "taxi", "--server", server.grpc, "--job", taxi_job, "--out", tmp_path / "taxi.svg", token=A)
    status, headers, body = server.get(f"/api/v1/jobs/{taxi_job}/result?part=document", token=A)
    assert status == 200 and body == (tmp_path / "r.json").read_bytes()
    assert "attachment" in headers["Content-Disposition"]
    status, _, body = server.get(f"/api/v1/jobs/{taxi_job}/result?part=table", token=A)
    assert status == 200 and body == (tmp_path / "t.csv").read_bytes()
    status, headers, body = server.get(f"/api/v1/jobs/{taxi_job}/reward.svg", token=A)
    assert status == 200 and headers["Content-Type"] == "image/svg+xml"
    assert body == (tmp_path / "taxi.svg").read_bytes()


def test_continuous_job_has_a_surface_model_and_slice_errors(server, cli, lqg_dataset, tmp_path):
    job_id = submit(cli, server, lqg_dataset, "--sigma", 1.0)
    assert wait_job(server, job_id)["state"] == "JOB_STATE_SUCCEEDED"
    cli("result", "--server", server.grpc, "--job", job_id, "--model", tmp_path / "m.json", token=A)
    cli("plot", "surface", "--model", tmp_path / "m.json", "--out", tmp_path / "s.svg")
    status, _, body = server.get(f"/api/v1/jobs/{job_id}/result?part=model", token=A)
    assert status == 200 and body == (tmp_path / "m.json").read_bytes()
    assert server.get(f"/api/v1/jobs/{job_id}/reward.svg", token=A)[2] == (tmp_path / "s.svg").read_bytes()
    status, _, body = server.get(f"/api/v1/jobs/{job_id}/reward.svg?x=state_3", token=A)
    assert status == 400 and 'x: \\"state_3\\" is not state_0..state_0' in body.decode()
    assert server.get(f"/api/v1/jobs/{job_id}/result?part=table", token=A)[0] == 412


@pytest.mark.parametrize("data, flags", [
    ("taxi", ["--eps", "0.05", "--criterion", "tr-heu", "--definiteness-ratio", "0.25", "--l2", "0.001",
              "--occupancy", "monte-carlo", "--seed", "11", "--label", "who=it's me", "--label", "k=v w"]),
    ("lqg", ["--sigma", "0.7", "--penalize", "--neighbors", "3", "--alpha", "0", "--generalize", "none",
             "--value-bandwidth-rule", "scale", "--max-samples", "2000", "--absorbing-rule", "eco-r",
             "--seed", "3"]),
])
def test_the_reproduce_command_submits_the_same_spec(server, cli, crirl_bin, taxi_dataset, lqg_dataset,
                                                     data, flags):
    from crirl.v1 import crirl_pb2 as pb
    s, md = stub(server, A)
    original = submit(cli, server, {"taxi": taxi_dataset, "lqg": lqg_dataset}[data], *flags)
    line = server.json(f"/api/v1/jobs/{original}/command", A)["command"]
    args = shlex.split(line)
    assert args[:2] == ["crirl", "submit"] and args[args.index("--server") + 1] == server.grpc
    p = subprocess.run([crirl_bin, *args[1:]], capture_output=True, text=True, env={"CRIRL_TOKEN": A})
    assert p.returncode == 0, p.stderr
    again = p.stdout.strip()
    spec_a = s.GetJob(pb.GetJobRequest(job_id=original), metadata=md).spec
    spec_b = s.GetJob(pb.GetJobRequest(job_id=again), metadata=md).spec
    assert again != original and spec_a == spec_b
    assert spec_a.seed in (11, 3)


# -------------------------------------------------------------- in the browser

def test_no_token_shows_the_login_prompt(browser, server):
    browser.get(server.url("/static/app.css"))
    browser.execute_script("sessionStorage.clear()")
    browser.get(server.url("/"))
    WebDriverWait(browser, 30).until(ec.visibility_of_element_located((By.ID, "token")))
    assert "needs a token" in browser.find_element(By.ID, "login-message").text
    assert browser.find_element(By.ID, "status").text.startswith("UNAUTHENTICATED")


def test_list_follows_a_job_to_succeeded_without_a_reload(browser, server, cli, lqg_dataset, taxi_dataset):
    # One worker: the Taxi job waits in the queue behind a dense LQG job.
    blocker = submit(cli, server, lqg_dataset, "--sigma", 1.0, "--solver", "dense")
    job_id = submit(cli, server, taxi_dataset, "--eps", 0.1, "--label", "test=live")
    sign_in(browser, server, "/", A)
    browser.execute_script("window.__sameDocument = 'yes'")
    WebDriverWait(browser, 60).until(lambda b: row_state(b, job_id) in ("QUEUED", "RUNNING"))
    WebDriverWait(browser, 120).until(lambda b: row_state(b, job_id) == "SUCCEEDED")
    assert browser.execute_script("return window.__sameDocument") == "yes"  # no reload happened
    r = row(browser, job_id)
    assert r["progress"] == 1 and r["cells"][5] == "test=live"
    wait_job(server, blocker)
    # The state filter narrows the list.
    from selenium.webdriver.support.ui import Select
    Select(browser.find_element(By.ID, "state")).select_by_value("FAILED")
    WebDriverWait(browser, 30).until(lambda b: row_state(b, job_id) is None)
    assert "jobs/" not in browser.current_url


def test_job_page_draws_the_reward_and_a_nonblank_screenshot(browser, server, taxi_job, tmp_path):
    from PIL import Image
    sign_in(browser, server, f"/jobs/{taxi_job}", A)
    for image in ("reward-svg", "diagnostics-svg"):
        WebDriverWait(browser, 60).until(
            lambda b: b.find_element(By.ID, image).get_attribute("data-loaded") == "yes")
        WebDriverWait(browser, 30).until(
            lambda b: b.execute_script(f"return document.getElementById('{image}').naturalWidth") > 400)
    assert "passenger" not in browser.find_element(By.ID, "reward-svg").text  # an <img>, not inline SVG
    assert "crirl submit --server" in browser.find_element(By.ID, "command").text
    assert len(browser.find_elements(By.CSS_SELECTOR, "#phase-bar div")) >= 5
    assert browser.find_element(By.ID, "reward-controls").is_displayed() is False
    png = browser.get_screenshot_as_png()
    (tmp_path / "job.png").write_bytes(png)
    picture = Image.open(io.BytesIO(png)).convert("RGB")
    colours = picture.getcolors(maxcolors=1 << 20)
    assert colours is not None and len(colours) > 50, "the screenshot is blank or nearly"
    # Scrolled to the map, the viridis cells are there.
    browser.execute_script("document.getElementById('reward-svg').scrollIntoView()")
    picture = Image.open(io.BytesIO(browser.get_screenshot_as_png())).convert("RGB")
    top = max(picture.getcolors(maxcolors=1 << 20))[1]
    assert top != (0, 0, 0)
    assert sum(1 for _, c in picture.getcolors(maxcolors=1 << 20) if c[2] > c[0] + 40) > 20


def test_tenant_b_cannot_open_the_job_page_of_a(browser, server, taxi_job):
    sign_in(browser, server, f"/jobs/{taxi_job}", B)
    WebDriverWait(browser, 30).until(lambda b: b.find_element(By.ID, "error").is_displayed())
    text = browser.find_element(By.ID, "error").text
    assert text.startswith("NOT_FOUND") and taxi_job in text
    assert browser.find_element(By.ID, "facts").text == ""


def test_a_label_with_a_script_renders_as_text(browser, server, taxi_job):
    sign_in(browser, server, "/", A)
    WebDriverWait(browser, 30).until(lambda b: row_state(b, taxi_job) == "SUCCEEDED")
    r = row(browser, taxi_job)
    assert r["cells"][5] == "note=<script>window.__injected = 1</script><img src=x onerror=alert(1)>"
    assert r["scripts"] == 0 and r["images"] == 0
    assert browser.execute_script("return window.__injected === undefined")
    browser.get(server.url(f"/jobs/{taxi_job}"))
    WebDriverWait(browser, 30).until(lambda b: "<script>" in b.find_element(By.ID, "facts").text)
    assert browser.find_elements(By.CSS_SELECTOR, "#facts script, #facts img") == []
    assert browser.execute_script("return window.__injected === undefined")


def test_job_page_follows_a_live_job_to_its_pictures(browser, server, cli, lqg_dataset, taxi_dataset):
    blocker = submit(cli, server, lqg_dataset, "--sigma", 1.0, "--solver", "dense")
    job_id = submit(cli, server, taxi_dataset, "--eps", 0.1, "--label", "test=page")
    # A live job's events come back as a poll (finished false), not an error.
    got = server.json(f"/api/v1/jobs/{job_id}/events", A)
    if server.json(f"/api/v1/jobs/{job_id}", A)["state"] in ("JOB_STATE_QUEUED", "JOB_STATE_RUNNING"):
        assert got["finished"] is False and int(got["events"][0]["sequence"]) == 1
    sign_in(browser, server, f"/jobs/{job_id}", A)
    browser.execute_script("window.__sameDocument = 'yes'")
    WebDriverWait(browser, 60).until(
        lambda b: b.execute_script("return document.body.dataset.state") in ("QUEUED", "RUNNING"))
    WebDriverWait(browser, 120).until(
        lambda b: b.find_element(By.ID, "reward-svg").get_attribute("data-loaded") == "yes")
    assert browser.execute_script("return window.__sameDocument") == "yes"
    assert browser.execute_script("return document.body.dataset.state") == "SUCCEEDED"
    assert not browser.find_element(By.ID, "error").is_displayed()
    sequences = [int(r.find_element(By.TAG_NAME, "td").text)
                 for r in browser.find_elements(By.CSS_SELECTOR, "#events tbody tr")]
    assert sequences == list(range(1, len(sequences) + 1)) and len(sequences) >= 10
    wait_job(server, blocker)


def test_https_with_the_grpc_certificate(browser, tls_server, cli):
    import ssl as ssl_module
    host, port = tls_server.http.rsplit(":", 1)
    served = ssl_module.get_server_certificate((host, int(port)))
    with open(tls_server.cafile) as f:
        assert ssl_module.PEM_cert_to_DER_cert(served) == ssl_module.PEM_cert_to_DER_cert(f.read())
    status, _, body = tls_server.get("/api/v1/jobs")
    assert status == 401 and json.loads(body)["code"] == "UNAUTHENTICATED"
    assert tls_server.json("/api/v1/jobs", A) == {"jobs": [], "nextPageToken": ""}
    # gRPC on the same certificate.
    cli("list", "--server", tls_server.grpc, "--tls-ca", tls_server.cafile, token=A)
    sign_in(browser, tls_server, "/", A)
    WebDriverWait(browser, 30).until(
        lambda b: "jobs on this page" in b.find_element(By.ID, "status").text)
    assert browser.current_url.startswith("https://")
