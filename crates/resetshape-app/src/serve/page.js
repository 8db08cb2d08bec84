// The designer's page. It holds the configuration as TOML text and the user's pending
// edits; the server derives the inputs from the configuration (with units and bounds from
// the configuration reference) and runs the command line's jobs on every change.
"use strict";

const token = new URLSearchParams(location.search).get("token") || "";
const $ = (id) => document.getElementById(id);

const state = {
  toml: "",
  fields: [],
  edits: new Map(),   // path -> literal typed, not yet accepted by the server
  generation: 0,
  reference: null,    // id -> value of the pinned design
  numbers: [],
  inputAt: null,      // performance.now() of the last input event
  timings: [],        // {inputToRedrawMs, requestToRedrawMs, serverMs}
  busy: false,
};
window.resetshape = state;

async function api(path, body) {
  const init = { method: body === undefined ? "GET" : "POST",
                 headers: { "X-Resetshape-Token": token } };
  if (body !== undefined) {
    init.headers["Content-Type"] = "application/json";
    init.body = JSON.stringify(body);
  }
  const r = await fetch(path, init);
  const type = r.headers.get("Content-Type") || "";
  const payload = type.startsWith("application/json") ? await r.json() : await r.text();
  if (r.status === 422) {
    const e = new Error(payload.error.message);
    e.field = payload.error.field;
    throw e;
  }
  if (!r.ok) throw new Error(`${r.status}: ${typeof payload === "string" ? payload : JSON.stringify(payload)}`);
  return payload;
}

function setStatus(text) { $("status").textContent = text; }

function showError(e) {
  document.querySelectorAll(".field .err").forEach((s) => { s.textContent = ""; });
  document.querySelectorAll(".field input.invalid").forEach((i) => i.classList.remove("invalid"));
  const box = $("error");
  if (!e) { box.hidden = true; box.textContent = ""; document.body.dataset.error = ""; return; }
  box.hidden = false;
  box.textContent = e.message + (state.numbers.length ? " — the last valid design stays on screen." : "");
  document.body.dataset.error = e.field || "general";
  const span = e.field && document.getElementById("e:" + e.field);
  if (span) {
    span.textContent = e.message;
    const input = document.getElementById("f:" + e.field);
    if (input) input.classList.add("invalid");
  }
}

function renderFields(fields) {
  state.fields = fields;
  const aside = $("fields");
  aside.textContent = "";
  const groups = new Map();
  for (const f of fields) {
    if (!groups.has(f.group)) {
      const fs = document.createElement("fieldset");
      const lg = document.createElement("legend");
      lg.textContent = f.group;
      fs.appendChild(lg);
      aside.appendChild(fs);
      groups.set(f.group, fs);
    }
    const row = document.createElement("div");
    row.className = "field";
    const label = document.createElement("label");
    label.textContent = f.key;
    label.htmlFor = "f:" + f.path;
    label.title = f.meaning;
    const input = document.createElement("input");
    input.id = "f:" + f.path;
    input.dataset.path = f.path;
    input.value = f.value;
    input.placeholder = f.default ? "default" : "";
    input.title = `${f.meaning}\nbound: ${f.bound}` + (f.default ? `\ndefault: ${f.default}` : "");
    input.addEventListener("input", () => {
      state.inputAt = performance.now();
      state.edits.set(f.path, input.value);
      schedule();
    });
    const unit = document.createElement("span");
    unit.className = "unit";
    unit.textContent = (f.unit && f.unit !== "–" ? f.unit + " · " : "") + f.bound;
    const err = document.createElement("span");
    err.className = "err";
    err.id = "e:" + f.path;
    row.append(label, input, unit, err);
    groups.get(f.group).appendChild(row);
  }
}

// New values from the server without re-creating inputs (the user may be typing).
function refreshFields(fields) {
  const same = fields.length === state.fields.length &&
    fields.every((f, i) => f.path === state.fields[i].path);
  if (!same) { renderFields(fields); return; }
  state.fields = fields;
  for (const f of fields) {
    const input = document.getElementById("f:" + f.path);
    if (input && !state.edits.has(f.path) && document.activeElement !== input) input.value = f.value;
  }
}

function drawNumbers(numbers) {
  state.numbers = numbers;
  if (!state.reference) return drawTable();
  drawTable();
}

function drawTable() {
  const body = document.querySelector("#numbers tbody");
  body.textContent = "";
  for (const n of state.numbers) {
    const tr = document.createElement("tr");
    const ref = state.reference ? state.reference.get(n.id) : undefined;
    const cells = [n.label, n.value, ref === undefined ? "–" : ref];
    cells.forEach((c, i) => {
      const td = document.createElement("td");
      td.textContent = c;
      if (i === 1) { td.id = "n:" + n.id; if (ref !== undefined && ref !== n.value) td.className = "changed"; }
      if (i === 2) td.id = "r:" + n.id;
      tr.appendChild(td);
    });
    body.appendChild(tr);
  }
}

// `replace`: the figures of the page stage are the whole set (a report's figures of an
// older design go); the report's are added to them.
function drawFigures(figures, replace) {
  const box = $("figures");
  if (replace) {
    const ids = new Set(figures.map((f) => "fig-" + f.id));
    [...box.children].forEach((fig) => { if (!ids.has(fig.id)) fig.remove(); });
  }
  for (const f of figures) {
    let fig = document.getElementById("fig-" + f.id);
    if (!fig) {
      fig = document.createElement("figure");
      fig.id = "fig-" + f.id;
      box.appendChild(fig);
    }
    // The SVG is the project's own renderer's, with every text escaped.
    fig.innerHTML = f.svg + `<figcaption>${escapeHtml(f.title)}</figcaption>`;
  }
}

function escapeHtml(s) {
  return s.replace(/[&<>"]/g, (c) => ({ "&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;" })[c]);
}

function drawTables(tables) {
  const box = $("tables");
  box.textContent = "";
  for (const t of tables) {
    const table = document.createElement("table");
    const cap = document.createElement("caption");
    cap.textContent = t.caption;
    table.appendChild(cap);
    const head = document.createElement("tr");
    for (const h of t.header) { const th = document.createElement("th"); th.textContent = h; head.appendChild(th); }
    table.appendChild(head);
    for (const r of t.rows) {
      const tr = document.createElement("tr");
      for (const c of r) { const td = document.createElement("td"); td.textContent = c; tr.appendChild(td); }
      table.appendChild(tr);
    }
    box.appendChild(table);
  }
}

function accept(result, sentEdits) {
  state.toml = result.toml;
  for (const [p, v] of sentEdits) if (state.edits.get(p) === v) state.edits.delete(p);
  refreshFields(result.fields);
  if (result.stage === "full") {
    // The report's numbers (the H_β LMI) replace the page's of the same id; the page's
    // time-response numbers stay.
    const byId = new Map(result.numbers.map((n) => [n.id, n]));
    const merged = state.numbers.map((n) => byId.get(n.id) || n);
    for (const n of result.numbers) if (!state.numbers.some((m) => m.id === n.id)) merged.push(n);
    drawNumbers(merged);
    drawFigures(result.figures, false);
    drawTables(result.tables);
    $("printed").textContent = result.text || "";
  } else {
    drawNumbers(result.numbers);
    drawFigures(result.figures, true);
    drawTables([]);
    $("printed").textContent = "";
  }
}

let timer = null;
function schedule() {
  clearTimeout(timer);
  timer = setTimeout(runUpdate, 100);
}

const serverMs = (r) => r.timing_ms.reduce((a, [, t]) => a + t, 0);

// After every change: the page stage (issue 31's list: loops, verdicts, exact time
// responses, figures) in one request.
async function runUpdate() {
  const generation = ++state.generation;
  const inputAt = state.inputAt;
  const edits = [...state.edits];
  document.body.dataset.done = "";
  document.body.dataset.report = "";
  setStatus("computing…");
  try {
    const sentAt = performance.now();
    const page = await api("/api/update", { toml: state.toml, edits, generation, stage: "page" });
    if (page.stale || generation !== state.generation) return;
    showError(null);
    accept(page, edits);
    if (!state.reference) pin();
    requestAnimationFrame(() => {
      const now = performance.now();
      state.timings.push({ inputToRedrawMs: inputAt === null ? null : now - inputAt,
                           requestToRedrawMs: now - sentAt, serverMs: serverMs(page) });
      document.body.dataset.done = String(generation);
    });
    setStatus(`up to date (server ${serverMs(page).toFixed(0)} ms)`);
  } catch (e) {
    if (generation !== state.generation) return;
    showError(e);
    setStatus("error");
    document.body.dataset.done = String(generation);
  }
}

// On request: the DF prediction (the exact steady state's peak error), the H_β LMI and
// the whole report for the shown design; a change made meanwhile abandons it.
async function runReport() {
  const generation = state.generation;
  document.body.dataset.report = "";
  setStatus("DF prediction and report…");
  try {
    const full = await api("/api/update", { toml: state.toml, edits: [], generation, stage: "full" });
    if (full.stale || generation !== state.generation) return;
    accept(full, []);
    setStatus(`report up to date (server ${serverMs(full).toFixed(0)} ms)`);
    document.body.dataset.report = String(generation);
  } catch (e) {
    if (generation !== state.generation) return;
    showError(e);
    setStatus("error");
    document.body.dataset.report = "error";
  }
}

function pin() {
  state.reference = new Map(state.numbers.map((n) => [n.id, n.value]));
  drawTable();
}

function download(name, text, type) {
  const a = document.createElement("a");
  a.href = URL.createObjectURL(new Blob([text], { type }));
  a.download = name;
  document.body.appendChild(a);
  a.click();
  a.remove();
}

async function withButtons(label, f) {
  if (state.busy) return;
  state.busy = true;
  document.querySelectorAll("#buttons button").forEach((b) => { b.disabled = true; });
  setStatus(label);
  try { await f(); } catch (e) { showError(e); setStatus("error"); document.body.dataset.done = "error"; }
  finally {
    state.busy = false;
    document.querySelectorAll("#buttons button").forEach((b) => { b.disabled = false; });
  }
}

function replaceConfig(result) {
  state.toml = result.toml;
  state.edits.clear();
  renderFields(result.fields);
  state.inputAt = null;
  return runUpdate();
}

$("tune").addEventListener("click", () => withButtons("tuning…", async () => {
  document.body.dataset.done = "";
  const poll = setInterval(async () => {
    try { const p = await api("/api/progress"); setStatus(`tuning… ${p.evaluations} evaluations`); } catch (e) { /* shown at the end */ }
  }, 200);
  try {
    const r = await api("/api/tune", { toml: state.toml, edits: [...state.edits] });
    document.body.dataset.tuned = String(r.evaluations);
    await replaceConfig(r);
  } finally { clearInterval(poll); }
}));

$("save").addEventListener("click", () => withButtons("saving…", async () => {
  const r = await api("/api/save", { toml: state.toml, edits: [...state.edits] });
  state.saved = r.toml;
  download(r.name, r.toml, "application/toml");
  setStatus("saved");
}));

$("export").addEventListener("click", () => withButtons("exporting…", async () => {
  const r = await api("/api/export", { toml: state.toml, edits: [...state.edits],
    fs_hz: $("export-fs").value, controller: $("export-controller").value });
  for (const f of r.files) download(f.name, f.content, "text/plain");
  state.exported = r.files.map((f) => f.name);
  setStatus(`exported ${state.exported.join(", ")}`);
}));

$("load").addEventListener("change", () => withButtons("loading…", async () => {
  const file = $("load").files[0];
  if (!file) return;
  const content = await file.text();
  const r = await api("/api/upload", { name: file.name, content, toml: state.toml });
  await replaceConfig(r);
  // What the importer read (points, range, columns), as `design` prints it.
  if (r.read.length) setStatus(r.read.join("; "));
}));

$("pin").addEventListener("click", pin);
$("report").addEventListener("click", runReport);

(async () => {
  try {
    const s = await api("/api/start");
    $("origin").textContent = s.origin;
    $("tune").title += ` (${s.tuner})`;
    for (const c of s.export_controllers) {
      const o = document.createElement("option");
      o.value = c; o.textContent = c;
      $("export-controller").appendChild(o);
    }
    await replaceConfig(s);
  } catch (e) { showError(e); setStatus("error"); }
})();
