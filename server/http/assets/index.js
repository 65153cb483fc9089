// `/`: the job list (live: polled every second while the tab is open),
// filtered by state, paginated as ListJobs, and the datasets.
'use strict';

(() => {
  const PAGE_SIZE = 50;
  const POLL_MS = 1000;
  let pageToken = '';
  let nextToken = '';
  let timer = null;

  function jobRow(job) {
    const tr = document.createElement('tr');
    tr.dataset.jobId = job.jobId;
    const idCell = document.createElement('td');
    const link = crirl.el('a', job.jobId);
    link.href = '/jobs/' + encodeURIComponent(job.jobId);
    idCell.appendChild(link);
    tr.appendChild(idCell);
    const state = crirl.shortState(job.state);
    tr.appendChild(crirl.el('td', state, 'state state-' + state));
    tr.appendChild(crirl.el('td', job.phase));
    const progressCell = document.createElement('td');
    const bar = document.createElement('progress');
    bar.max = 1;
    bar.value = Number(job.progress || 0);
    progressCell.appendChild(bar);
    progressCell.appendChild(crirl.el('span', ' ' + Math.round(100 * bar.value) + '%'));
    tr.appendChild(progressCell);
    tr.appendChild(crirl.el('td', (job.spec && job.spec.datasetId || '').slice(0, 19) + '…'));
    tr.appendChild(crirl.el('td', crirl.labels(job.spec && job.spec.labels), 'wrap labels'));
    tr.appendChild(crirl.el('td', crirl.time(job.createTime)));
    tr.appendChild(crirl.el('td', crirl.duration(crirl.seconds(job.startTime, job.endTime))));
    return tr;
  }

  function query() {
    const params = new URLSearchParams({ page_size: String(PAGE_SIZE) });
    const state = document.getElementById('state').value;
    if (state) params.set('state', state);
    if (pageToken) params.set('page_token', pageToken);
    return params.toString();
  }

  async function loadJobs() {
    const status = document.getElementById('status');
    try {
      const list = await crirl.api('/api/v1/jobs?' + query());
      const jobs = list.jobs || [];
      const rows = jobs.map(jobRow);
      document.querySelector('#jobs tbody').replaceChildren(...rows);
      document.getElementById('no-jobs').hidden = jobs.length > 0;
      nextToken = list.nextPageToken || '';
      document.getElementById('next-page').disabled = !nextToken;
      status.textContent = jobs.length + ' jobs on this page, updated ' +
                           new Date().toLocaleTimeString();
      // When the first page of jobs was on screen (bench/web_view_bench.py).
      if (!document.body.dataset.renderedMs) {
        document.body.dataset.renderedMs = String(Math.round(performance.now()));
      }
      document.body.dataset.loaded = 'jobs';
      return true;
    } catch (error) {
      status.textContent = error.message;
      return !(error instanceof crirl.ApiError && error.status === 401);
    }
  }

  async function loadDatasets() {
    try {
      const list = await crirl.api('/api/v1/datasets?page_size=100');
      const rows = (list.datasets || []).map((d) => {
        const tr = document.createElement('tr');
        tr.appendChild(crirl.el('td', d.datasetId, 'wrap'));
        tr.appendChild(crirl.el('td', d.header && d.header.continuous ? 'continuous' : 'finite'));
        tr.appendChild(crirl.el('td', d.numEpisodes));
        tr.appendChild(crirl.el('td', d.numSteps));
        tr.appendChild(crirl.el('td', crirl.bytes(d.sizeBytes)));
        tr.appendChild(crirl.el('td', crirl.time(d.createTime)));
        return tr;
      });
      document.querySelector('#datasets tbody').replaceChildren(...rows);
      document.getElementById('no-datasets').hidden = rows.length > 0;
    } catch (error) { /* the job list reports it */ }
  }

  // Polls until a 401 (then the login prompt's submit restarts it).
  async function poll() {
    clearTimeout(timer);
    const goOn = await loadJobs();
    if (goOn) timer = setTimeout(poll, POLL_MS);
  }

  function restart() {
    poll();
    loadDatasets();
  }

  crirl.setupLogin(restart);
  document.getElementById('state').addEventListener('change', () => { pageToken = ''; poll(); });
  document.getElementById('first-page').addEventListener('click', () => { pageToken = ''; poll(); });
  document.getElementById('next-page').addEventListener('click', () => {
    pageToken = nextToken;
    poll();
  });
  setInterval(loadDatasets, 10000);
  restart();
})();
