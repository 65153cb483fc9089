// Shared by the pages: the tab's token (sessionStorage, sent as the
// Authorization header, never in a URL), the API call that turns a 401
// into the login prompt, and DOM helpers that only ever set text
// (textContent), so no client-supplied string is parsed as HTML.
'use strict';

const crirl = (() => {
  const TOKEN_KEY = 'crirl.token';
  let onLogin = null;

  function token() { return sessionStorage.getItem(TOKEN_KEY) || ''; }

  function headers() {
    const t = token();
    return t ? { Authorization: 'Bearer ' + t } : {};
  }

  class ApiError extends Error {
    constructor(status, code, message) {
      super(code + ': ' + message);
      this.status = status;
      this.code = code;
    }
  }

  // The login prompt: asks once, keeps the token for this tab, then runs the
  // page's reload callback.
  function showLogin(message) {
    const form = document.getElementById('login');
    document.getElementById('login-message').textContent = message || '';
    form.hidden = false;
    document.getElementById('token').focus();
  }

  function setupLogin(reload) {
    onLogin = reload;
    const form = document.getElementById('login');
    form.addEventListener('submit', (event) => {
      event.preventDefault();
      const input = document.getElementById('token');
      sessionStorage.setItem(TOKEN_KEY, input.value.trim());
      input.value = '';
      form.hidden = true;
      if (onLogin) onLogin();
    });
  }

  async function fetchOrThrow(path) {
    const response = await fetch(path, { headers: headers(), cache: 'no-store' });
    if (response.ok) return response;
    let code = 'HTTP_' + response.status, message = response.statusText;
    try {
      const body = await response.json();
      code = body.code || code;
      message = body.message || message;
    } catch (e) { /* not JSON */ }
    if (response.status === 401) {
      showLogin(token() ? 'The token was refused: ' + message : 'This server needs a token.');
    }
    throw new ApiError(response.status, code, message);
  }

  async function api(path) { return (await fetchOrThrow(path)).json(); }

  // An image from the API (the token is a header, so <img src> cannot ask
  // for it): fetched as a blob and shown through an object URL.
  async function image(img, path) {
    const blob = await (await fetchOrThrow(path)).blob();
    if (img.dataset.url) URL.revokeObjectURL(img.dataset.url);
    const url = URL.createObjectURL(blob);
    img.dataset.url = url;
    img.src = url;
  }

  async function download(path, filename) {
    const blob = await (await fetchOrThrow(path)).blob();
    const url = URL.createObjectURL(blob);
    const a = document.createElement('a');
    a.href = url;
    a.download = filename;
    document.body.appendChild(a);
    a.click();
    a.remove();
    setTimeout(() => URL.revokeObjectURL(url), 10000);
  }

  // <tag class=...>text</tag>: text only, never markup.
  function el(tag, text, className) {
    const node = document.createElement(tag);
    if (text !== undefined && text !== null) node.textContent = String(text);
    if (className) node.className = className;
    return node;
  }

  function shortState(state) { return (state || '').replace(/^JOB_STATE_/, ''); }

  function isFinal(state) {
    return ['SUCCEEDED', 'FAILED', 'CANCELLED'].includes(shortState(state));
  }

  function time(ts) {
    if (!ts || ts.startsWith('1970-01-01')) return '';
    const d = new Date(ts);
    return isNaN(d) ? '' : d.toISOString().replace('T', ' ').replace(/\.\d+Z$/, 'Z');
  }

  function seconds(a, b) {
    if (!a || a.startsWith('1970-01-01')) return null;
    const end = b && !b.startsWith('1970-01-01') ? new Date(b) : new Date();
    return (end - new Date(a)) / 1000;
  }

  function duration(s) {
    if (s === null || isNaN(s)) return '';
    if (s < 60) return s.toFixed(1) + ' s';
    if (s < 3600) return Math.floor(s / 60) + ' min ' + Math.round(s % 60) + ' s';
    return Math.floor(s / 3600) + ' h ' + Math.round((s % 3600) / 60) + ' min';
  }

  function bytes(n) {
    n = Number(n || 0);
    if (n < 1024) return n + ' B';
    if (n < 1 << 20) return (n / 1024).toFixed(1) + ' KiB';
    return (n / (1 << 20)).toFixed(1) + ' MiB';
  }

  function labels(map) {
    return Object.keys(map || {}).sort().map((k) => k + '=' + map[k]).join(', ');
  }

  function showError(node, error) {
    node.textContent = error.message;
    node.hidden = false;
  }

  return { api, image, download, el, setupLogin, showLogin, shortState, isFinal, time, seconds,
           duration, bytes, labels, showError, ApiError };
})();
