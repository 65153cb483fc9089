// `/jobs/ID`: the job's facts and live progress, its phase timeline (the
// events of WatchJob, long-polled), and once it SUCCEEDED the reward and
// diagnostics pictures drawn by the server (core/figures, as `crirl plot`),
// the downloads and the `crirl submit` line that repeats it.
'use strict';

(() => {
  const POLL_MS = 1000;
  const jobId = decodeURIComponent(location.pathname.split('/')[2] || '');
  const base = '/api/v1/jobs/' + encodeURIComponent(jobId);
  let lastSequence = 0;
  let events = [];
  let timer = null;
  let resultShown = false;
  let continuous = false;

  function fact(dl, name, value) {
    if (value === undefined || value === null || value === '') return;
    dl.appendChild(crirl.el('dt', name));
    dl.appendChild(crirl.el('dd', value));
  }

  function showJob(job) {
    const state = crirl.shortState(job.state);
    document.getElementById('title').textContent = 'Job ' + job.jobId;
    document.title = 'crirl job ' + job.jobId;
    const dl = document.getElementById('facts');
    dl.replaceChildren();
    fact(dl, 'State', state);
    fact(dl, 'Phase', job.phase);
    fact(dl, 'Progress', Math.round(100 * Number(job.progress || 0)) + '%');
    fact(dl, 'Dataset', job.spec && job.spec.datasetId);
    fact(dl, 'Labels', crirl.labels(job.spec && job.spec.labels));
    fact(dl, 'Tenant', job.tenant);
    fact(dl, 'Created', crirl.time(job.createTime));
    fact(dl, 'Started', crirl.time(job.startTime));
    fact(dl, 'Ended', crirl.time(job.endTime));
    fact(dl, 'Duration', crirl.duration(crirl.seconds(job.startTime, job.endTime)));
    fact(dl, 'Attempts', job.attempts);
    if (job.error && job.error.code) fact(dl, 'Error', job.error.message);
    dl.querySelectorAll('dd')[0].className = 'state state-' + state;
    document.getElementById('progress').value = Number(job.progress || 0);
    document.body.dataset.state = state;
  }

  // One segment per phase, as wide as the time from its first event to the
  // next phase's.
  function showTimeline() {
    const tbody = document.querySelector('#events tbody');
    tbody.replaceChildren(...events.map((e) => {
      const tr = document.createElement('tr');
      tr.appendChild(crirl.el('td', e.sequence));
      tr.appendChild(crirl.el('td', crirl.time(e.time)));
      tr.appendChild(crirl.el('td', crirl.shortState(e.state)));
      tr.appendChild(crirl.el('td', e.phase));
      tr.appendChild(crirl.el('td', Math.round(100 * Number(e.progress || 0)) + '%'));
      tr.appendChild(crirl.el('td', e.message, 'wrap'));
      return tr;
    }));
    const phases = [];
    for (const e of events) {
      if (!e.phase) continue;
      const t = new Date(e.time).getTime();
      if (!phases.length || phases[phases.length - 1].name !== e.phase) {
        phases.push({ name: e.phase, start: t, end: t });
      } else {
        phases[phases.length - 1].end = t;
      }
    }
    for (let i = 0; i + 1 < phases.length; ++i) phases[i].end = phases[i + 1].start;
    const total = phases.reduce((s, p) => s + Math.max(p.end - p.start, 1), 0);
    const bar = document.getElementById('phase-bar');
    bar.replaceChildren(...phases.map((p, i) => {
      const ms = Math.max(p.end - p.start, 1);
      const div = crirl.el('div', p.name, 'phase-' + (i % 6));
      div.style.flexGrow = String(ms / total);
      div.title = p.name + ': ' + crirl.duration(ms / 1000);
      return div;
    }));
  }

  async function showPicture(imgId, errorId, path) {
    const img = document.getElementById(imgId);
    const error = document.getElementById(errorId);
    error.hidden = true;
    try {
      await crirl.image(img, path);
      img.dataset.loaded = 'yes';
    } catch (e) {
      img.removeAttribute('src');
      crirl.showError(error, e);
    }
  }

  function rewardPath() {
    if (!continuous) return base + '/reward.svg';
    const params = new URLSearchParams({ x: document.getElementById('x').value,
                                         y: document.getElementById('y').value });
    if (document.getElementById('width').checked) params.set('width', '1');
    return base + '/reward.svg?' + params.toString();
  }

  async function showResult() {
    resultShown = true;
    document.getElementById('result-section').hidden = false;
    const summary = await crirl.api(base + '/result?part=summary');
    continuous = Boolean(summary.continuousModel && summary.continuousModel.stateDim);
    document.getElementById('reward-controls').hidden = !continuous;
    // Bootstrap intervals (issue 25): their width can be drawn instead.
    document.getElementById('width-control').hidden = !(continuous && summary.bootstrap);
    document.getElementById('download-table').hidden = continuous;
    document.getElementById('download-model').hidden = !continuous;
    await Promise.all([showPicture('reward-svg', 'reward-error', rewardPath()),
                       showPicture('diagnostics-svg', 'diagnostics-error',
                                   base + '/diagnostics.svg')]);
  }

  async function showCommand() {
    const c = await crirl.api(base + '/command');
    document.getElementById('command').textContent = c.command;
    document.getElementById('command-notes').replaceChildren(
        ...(c.notes || []).map((n) => crirl.el('li', n)));
  }

  async function refresh() {
    clearTimeout(timer);
    const error = document.getElementById('error');
    try {
      const job = await crirl.api(base);
      error.hidden = true;
      showJob(job);
      const got = await crirl.api(base + '/events?after_sequence=' + lastSequence);
      for (const e of got.events || []) {
        events.push(e);
        lastSequence = Math.max(lastSequence, Number(e.sequence));
      }
      showTimeline();
      if (document.getElementById('command').textContent === '') await showCommand();
      const state = crirl.shortState(job.state);
      if (state === 'SUCCEEDED' && !resultShown) await showResult();
      if (!crirl.isFinal(state) || !got.finished) timer = setTimeout(refresh, POLL_MS);
    } catch (e) {
      crirl.showError(error, e);
      // 401: the login prompt restarts; 404 and the like are final.
      if (!(e instanceof crirl.ApiError)) timer = setTimeout(refresh, POLL_MS);
    }
  }

  crirl.setupLogin(refresh);
  document.getElementById('redraw').addEventListener('click', () =>
    showPicture('reward-svg', 'reward-error', rewardPath()));
  const fail = (e) => crirl.showError(document.getElementById('error'), e);
  document.getElementById('download-result').addEventListener('click', () =>
    crirl.download(base + '/result?part=document', jobId + '.result.json').catch(fail));
  document.getElementById('download-table').addEventListener('click', () =>
    crirl.download(base + '/result?part=table', jobId + '.reward_table.csv').catch(fail));
  document.getElementById('download-model').addEventListener('click', () =>
    crirl.download(base + '/result?part=model', jobId + '.reward_model.json').catch(fail));
  refresh();
})();
