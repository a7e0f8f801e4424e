// The dashboard: the task list, one task's page, the workers panel; polls every 2 s.
// The API token comes from the page's #token=… fragment (never sent to the server as part
// of a URL) or the token box, and is kept in localStorage. Text from the API is always set
// with textContent, never parsed as HTML.
"use strict";

const API = "/api/v1";
const POLL_MS = 2000;
const $ = id => document.getElementById(id);
let currentTask = null;
let viewer = null;
let meshFor = null;

function token() { return localStorage.getItem("samara-token") || ""; }

function takeTokenFromFragment() {
  const m = location.hash.match(/token=([^&]+)/);
  if (m) {
    localStorage.setItem("samara-token", decodeURIComponent(m[1]));
    history.replaceState(null, "", location.pathname + "#/");
  }
}

async function api(path, options = {}) {
  const headers = { Authorization: `Bearer ${token()}`, ...(options.headers || {}) };
  const response = await fetch(API + path, { ...options, headers });
  if (!response.ok) {
    let detail = response.statusText;
    try { detail = (await response.json()).detail || detail; } catch (_) { /* not JSON */ }
    const error = new Error(detail); error.status = response.status; throw error;
  }
  return response;
}
const getJSON = async path => (await api(path)).json();

function say(text) { const m = $("message"); m.textContent = text || ""; m.hidden = !text; }

function cell(row, text, cls) {
  const td = document.createElement("td");
  td.textContent = text === null || text === undefined ? "–" : String(text);
  if (cls) td.className = cls;
  row.appendChild(td);
  return td;
}
const num = v => (v === null || v === undefined ? "–" : Number(v).toPrecision(4));
const ago = t => `${Math.max(0, Math.round(Date.now() / 1000 - t))} s ago`;

async function refreshList() {
  const page = await getJSON("/tasks?limit=100");
  const body = $("task-table").querySelector("tbody");
  body.replaceChildren();
  page.items.forEach(t => {
    const tr = document.createElement("tr");
    tr.dataset.taskId = t.id;
    cell(tr, t.id.slice(0, 8));
    cell(tr, t.name);
    cell(tr, t.kind);
    cell(tr, t.status, `status-${t.status}`);
    const bar = cell(tr, "");
    bar.textContent = "";
    const outer = document.createElement("span"); outer.className = "progress";
    const inner = document.createElement("span"); inner.style.width = `${Math.round(100 * t.progress)}%`;
    outer.appendChild(inner); bar.appendChild(outer);
    cell(tr, num(t.best_loss));
    tr.addEventListener("click", () => { location.hash = `#/tasks/${t.id}`; });
    body.appendChild(tr);
  });
  $("no-tasks").hidden = page.items.length > 0;
}

function drawHistory(history) {
  const its = history.iterations;
  const centre = its.filter(h => h.center_loss !== null).map(h => [h.iteration, h.center_loss]);
  const probes = its.flatMap(h => h.probe_losses.map(l => [h.iteration, l]));
  Plot.draw($("loss-plot"), {
    series: [{ points: probes, mode: "points", label: "probes", color: "#9aa3b5" },
             { points: centre, mode: "line", label: "centre", color: "#b5542d" }],
    xlabel: "iteration", ylabel: "loss", empty: "waiting for the first iteration",
  });
  const keys = [...new Set(its.flatMap(h => Object.keys(h.center_weights || {})))].sort();
  Plot.draw($("weights-plot"), {
    series: keys.map(k => ({
      label: k, mode: "line",
      points: its.filter(h => h.center_weights && k in h.center_weights).map(h => [h.iteration, h.center_weights[k]]),
    })),
    xlabel: "iteration", ylabel: "weight",
  });
}

function percent(x) { return `${x >= 0 ? "+" : "−"}${Math.abs(100 * x).toFixed(1)} %`; }

function verdictLine(c, name) {
  if (!c) return "";
  const change = c.relative_change === null ? "–" : percent(c.relative_change);
  const ci = c.ci95 ? ` (95 % interval ${percent(c.ci95[0])} to ${percent(c.ci95[1])})` : "";
  const p = c.p_value === null ? "" : `, p = ${c.p_value.toPrecision(2)}`;
  return `optimised vs ${name}: ${change}${ci}${p}, ${c.pairs} paired flights: ${c.verdict}`;
}

function drawEvaluation(ev) {
  const table = $("evaluation-table");
  $("evaluation-none").hidden = !!ev;
  table.hidden = !ev;
  const body = table.querySelector("tbody");
  body.replaceChildren();
  if (!ev) { $("evaluation-verdict").textContent = ""; return; }
  $("evaluation-caption").textContent =
    `Evaluation: each design flown again under the same ${ev.reflights} fresh launches (lower loss is better)`;
  ev.designs.forEach(d => {
    const tr = document.createElement("tr");
    const best = ev.best_base !== null && d.label === `base:${ev.best_base}`;
    cell(tr, d.label + (best ? " (best base)" : ""));
    [num(d.mean), num(d.spread), `${d.done}/${d.flights}`].forEach(v => cell(tr, v));
    body.appendChild(tr);
  });
  const verdict = $("evaluation-verdict");
  verdict.replaceChildren();
  [[ev.comparison, `the best base (${ev.best_base})`], [ev.against_start, "the start"]].forEach(([c, name]) => {
    if (!c) return;
    const line = document.createElement("div");
    line.textContent = verdictLine(c, name);
    line.className = `verdict verdict-${c.verdict.replace(/ /g, "-")}`;
    verdict.appendChild(line);
  });
}

async function drawTrajectory(taskId) {
  let flight = null;
  try { flight = (await getJSON(`/tasks/${taskId}/best/trajectory`)).trajectory; } catch (_) { flight = null; }
  const pos = (flight && flight.position) || [];
  const t = (flight && flight.t) || [];
  Plot.draw($("trajectory-plot"), {
    series: [{ label: "height z", mode: "line", points: pos.map((p, i) => [t[i], p[2]]) },
             { label: "drift √(x²+y²)", mode: "line", points: pos.map((p, i) => [t[i], Math.hypot(p[0], p[1])]) }],
    xlabel: "t (s)", ylabel: "m", empty: "no finished sample yet",
  });
}

async function drawShape(task) {
  const key = JSON.stringify(task.best_weights);
  if (!task.best_weights || key === meshFor) return;
  meshFor = key;  // one request per new best design, however many polls pass meanwhile
  try {
    viewer.show(await getJSON(`/tasks/${task.id}/best/mesh`));
    $("shape-note").textContent = "";
  } catch (e) {
    meshFor = null;
    $("shape-note").textContent = `shape not available: ${e.message}`;
  }
}

async function refreshTask(taskId) {
  const task = await getJSON(`/tasks/${taskId}`);
  $("task-name").textContent = task.name;
  const badge = $("task-status");
  badge.textContent = task.status; badge.className = `badge status-${task.status}`;
  const allowed = { pause: ["pending", "running"], resume: ["paused"], cancel: ["pending", "running", "paused"] };
  document.querySelectorAll("[data-action]").forEach(b => { b.disabled = !allowed[b.dataset.action].includes(task.status); });
  $("task-meta").textContent =
    `${task.kind} · iteration ${task.iteration}/${task.iterations} · best loss ${num(task.best_loss)}` +
    ` · samples ${Object.entries(task.samples).map(([k, v]) => `${k} ${v}`).join(", ") || "none"}` +
    (task.error ? ` · error: ${task.error}` : "");
  drawHistory(await getJSON(`/tasks/${taskId}/history`));
  drawEvaluation(task.evaluation);
  await drawTrajectory(taskId);
  drawShape(task);  // shooting a new shape may take seconds: the tables do not wait for it
  const page = await getJSON(`/tasks/${taskId}/samples?limit=200`);
  const body = $("sample-table").querySelector("tbody");
  body.replaceChildren();
  page.items.slice().reverse().forEach(s => {
    const tr = document.createElement("tr");
    [s.iteration, s.key, s.role].forEach(v => cell(tr, v));
    cell(tr, s.status, `status-${s.status}`);
    [num(s.loss), s.worker, s.attempts].forEach(v => cell(tr, v));
    body.appendChild(tr);
  });
}

async function refreshWorkers() {
  const rows = await getJSON("/workers");
  const body = $("worker-table").querySelector("tbody");
  body.replaceChildren();
  rows.forEach(w => {
    const tr = document.createElement("tr");
    cell(tr, w.name); cell(tr, w.queues.join(", ")); cell(tr, w.arch);
    cell(tr, w.state, `status-${w.state}`); cell(tr, w.current_sample); cell(tr, w.jobs_done);
    cell(tr, ago(w.last_seen));
    body.appendChild(tr);
  });
  $("no-workers").hidden = rows.length > 0;
}

function route() {
  const m = location.hash.match(/^#\/tasks\/([0-9a-f]+)/);
  currentTask = m ? m[1] : null;
  $("list-view").hidden = !!currentTask;
  $("task-view").hidden = !currentTask;
  if (currentTask) {
    meshFor = null;
    $("download-ply").href = `${API}/tasks/${currentTask}/best/shape.ply`;
    $("download-svg").href = `${API}/tasks/${currentTask}/best/outline.svg`;
  }
  refresh();
}

async function download(event) {
  // Downloads need the token header, so they go through fetch rather than a plain link.
  event.preventDefault();
  try {
    const blob = await (await api(event.currentTarget.getAttribute("href").slice(API.length))).blob();
    const a = document.createElement("a");
    a.href = URL.createObjectURL(blob); a.download = event.currentTarget.getAttribute("href").split("/").pop();
    a.click();
  } catch (e) { say(`download failed: ${e.message}`); }
}

let refreshing = false;

async function refresh() {
  if (!token()) { say("Enter an API token (samara token create) to see your tasks."); return; }
  if (refreshing) return;  // a slow server must not pile polls up
  refreshing = true;
  try {
    if (currentTask) await refreshTask(currentTask); else await refreshList();
    await refreshWorkers();
    say("");
  } catch (e) {
    say(e.status === 401 ? "The API token was refused." : `Could not load: ${e.message}`);
  } finally {
    refreshing = false;
  }
}

function init() {
  takeTokenFromFragment();
  viewer = Viewer.create($("shape-view"));
  $("token-form").addEventListener("submit", e => {
    e.preventDefault();
    localStorage.setItem("samara-token", $("token-input").value.trim());
    $("token-input").value = "";
    refresh();
  });
  document.querySelectorAll("[data-action]").forEach(b => b.addEventListener("click", async () => {
    try { await api(`/tasks/${currentTask}/${b.dataset.action}`, { method: "POST" }); refresh(); }
    catch (e) { say(e.message); }
  }));
  $("download-ply").addEventListener("click", download);
  $("download-svg").addEventListener("click", download);
  window.addEventListener("hashchange", route);
  route();
  setInterval(refresh, POLL_MS);
}

document.addEventListener("DOMContentLoaded", init);
