// The experimenter page: login (session cookie), runs, links, live monitor with controls, spectator, replay,
// summary and export. Everything goes through /api/admin/*; the server audits every action. No globals.
import { el } from "./dom.js";
import { drawSnapshot } from "./game.js";

const $ = (id) => document.getElementById(id);
const state = { run: null, runs: [], watch: null, watchTimer: null, replay: null, replayTimer: null };

function showError(message) { $("error").hidden = !message; $("error").textContent = message || ""; }

async function api(path, body) {
  const response = await fetch(path, body === undefined ? {} :
    { method: "POST", headers: { "Content-Type": "application/json" }, body: JSON.stringify(body) });
  const data = await response.json().catch(() => ({}));
  if (!response.ok) {
    const error = new Error(typeof data.detail === "string" ? data.detail : (data.detail?.message ?? `error ${response.status}`));
    error.status = response.status; error.detail = data.detail;
    throw error;
  }
  return data;
}

async function act(path, body = {}) {
  try { showError(""); await api(path, body); await refresh(); } catch (error) { showError(error.message); }
}

$("login").addEventListener("submit", async (event) => {
  event.preventDefault();
  try { await api("/api/admin/login", { secret: $("secret").value }); $("secret").value = ""; await start(); }
  catch (error) { showError(error.status === 401 ? "Wrong admin secret." : error.message); }
});
$("logout").addEventListener("click", async () => { await api("/api/admin/logout", {}); location.reload(); });

async function start() {
  try { await api("/api/admin/session"); } catch (error) { $("login").hidden = false; $("panel").hidden = true; if (error.status !== 401) showError(error.message); return; }
  showError(""); $("login").hidden = true; $("panel").hidden = false;
  const configs = await api("/api/admin/configs");
  $("config-pick").replaceChildren(...configs.map((c) => el("option", { value: c.name, text: c.name })));
  const pick = () => { $("config-text").value = configs.find((c) => c.name === $("config-pick").value)?.toml ?? ""; };
  $("config-pick").onchange = pick; pick();
  await loadRuns();
  setInterval(() => { if (!document.hidden) refresh(); }, 2000);
}

async function loadRuns(select) {
  state.runs = await api("/api/admin/runs");
  $("run").replaceChildren(...state.runs.map((r) => el("option", { value: r.id, text: `#${r.id} ${r.name} ${r.version} (${r.status})` })));
  if (select) $("run").value = select;
  else if (state.runs.length) $("run").value = state.runs[state.runs.length - 1].id;
  chooseRun();
}

function chooseRun() {
  state.run = state.runs.find((r) => String(r.id) === $("run").value) ?? null;
  if (!state.run) return;
  $("link-condition").replaceChildren(...state.run.conditions.map((c) => el("option", { value: c, text: c })));
  $("sheet").href = `/admin/runs/${state.run.id}/sheet`;
  $("export").href = `/api/admin/runs/${state.run.id}/export`;
  $("export-pilot").href = `/api/admin/runs/${state.run.id}/export?include_pilot=true`;
  refresh();
}
$("run").addEventListener("change", chooseRun);

$("create-run").addEventListener("click", async () => {
  $("config-problems").hidden = true;
  try { const made = await api("/api/admin/runs", { config_toml: $("config-text").value }); await loadRuns(made.run_id); showError(""); }
  catch (error) {
    const problems = error.detail?.problems ?? [error.message];
    $("config-problems").replaceChildren(...problems.map((p) => el("li", { text: p }))); $("config-problems").hidden = false;
  }
});

$("make-links").addEventListener("click", async () => {
  try {
    const made = await api(`/api/admin/runs/${state.run.id}/codes`, { condition: $("link-condition").value,
      n: Number($("link-n").value), is_pilot: $("link-pilot").checked });
    $("links").replaceChildren(...made.links.map((link) => el("li", {}, el("a", { href: link, target: "_blank", text: link }))));
    refresh();
  } catch (error) { showError(error.message); }
});

function gameCell(game) {
  if (!game) return "–";
  const waiting = game.waiting_for?.length ? ` · waiting for seat ${game.waiting_for.join(", ")}` : "";
  return `${game.layout} · ${game.partner} · step ${game.t ?? "?"} · score ${game.score}${waiting}${game.paused ? " · PAUSED" : ""}`;
}

function button(text, onclick) { return el("button", { type: "button", class: "quiet", text, onclick }); }

async function refresh() {
  if (!state.run) return;
  let data;
  try { data = await api(`/api/admin/runs/${state.run.id}/monitor`); } catch (error) { showError(error.message); return; }
  const run = data.run;
  $("cells").textContent = Object.entries(run.conditions).map(([name, c]) => `${name}: ${c.units} of ${c.target_n} units`).join(" · ");
  $("open-link").textContent = run.is_open_enrollment ? `Open enrollment link: ${location.origin}/study?run=${run.id}&condition=<condition>` : "";
  $("teams").tBodies[0].replaceChildren(...data.teams.map((t) => {
    const controls = t.game ? [button("Watch", () => watch(t.game.game_id)), button("Pause", () => act(`/api/admin/games/${t.game.game_id}/pause`)),
      button("Resume", () => act(`/api/admin/games/${t.game.game_id}/resume`)),
      ...t.game.seat_kinds.map((kind, seat) => kind === "human" && !t.game.connected.includes(seat)
        ? button(`Replace seat ${seat} with an agent`, () => act(`/api/admin/games/${t.game.game_id}/replace`, { seat })) : null).filter(Boolean)] : [];
    if (t.status === "active") controls.push(button("End team", () => { const reason = prompt("Why end this team?"); if (reason) act(`/api/admin/teams/${t.id}/end`, { reason }); }));
    return el("tr", {}, el("td", { text: t.id }), el("td", { text: t.condition }), el("td", { text: `${t.order.join(" → ")} (${t.slot})` }),
      el("td", { text: t.status }), el("td", { text: `${t.games_done} / ${t.n_games}` }), el("td", { text: gameCell(t.game) }), el("td", {}, ...controls));
  }));
  $("participants").tBodies[0].replaceChildren(...data.participants.map((p) => {
    const controls = [
      p.game ? button("Watch", () => watch(p.game.game_id)) : null,
      button(p.is_pilot ? "Unmark pilot" : "Mark pilot", () => act(`/api/admin/participants/${p.id}/pilot`, { is_pilot: !p.is_pilot })),
      p.excluded ? null : button("Exclude", () => { const reason = prompt(`Why exclude ${p.code}?`); if (reason) act(`/api/admin/participants/${p.id}/exclude`, { reason }); }),
      p.status === "withdrawn" ? button("Delete data", () => confirm(`Delete ${p.code}'s data?`) && act(`/api/admin/participants/${p.id}/delete`)) : null,
      button("Note", () => { const text = prompt(`Note about ${p.code}`); if (text) act(`/api/admin/runs/${state.run.id}/notes?target=${encodeURIComponent(p.code)}`, { text }); }),
    ].filter(Boolean);
    const status = p.status + (p.is_pilot ? " · pilot" : "") + (p.excluded ? ` · excluded: ${p.excluded}` : "");
    return el("tr", {}, el("td", { text: p.code }), el("td", { text: p.condition }), el("td", { text: p.team_id ?? "–" }),
      el("td", { text: `${p.phase} (${p.phase_index + 1}/${p.n_phases})` }), el("td", { text: status }),
      el("td", { text: p.is_online ? "online" : "offline" }), el("td", { text: p.last_seen_at ? new Date(p.last_seen_at).toLocaleTimeString() : "–" }),
      el("td", { text: gameCell(p.game) }), el("td", {}, ...controls));
  }));
  $("notes").replaceChildren(...data.notes.map((n) => el("li", { text: `${new Date(n.at).toLocaleString()} · ${n.target}: ${n.text}` })));
  const summary = await api(`/api/admin/runs/${state.run.id}/summary`);
  $("summary").tBodies[0].replaceChildren(...summary.map((s) => el("tr", {}, el("td", { text: s.condition }), el("td", { text: s.partner }),
    el("td", { text: s.games_done }), el("td", { text: s.mean_score.toFixed(1) }))));
}

function watch(gameId) {
  state.watch = gameId;
  clearTimeout(state.watchTimer);
  const tick = async () => {
    if (state.watch !== gameId) return;
    try {
      const live = await api(`/api/admin/games/${gameId}/live`);
      drawSnapshot($("watch"), live.layout.grid, live.snapshot, -1, live.seat_kinds, 480, 320);
      $("watch-info").textContent = `Game ${gameId} · ${live.layout.name} · step ${live.t} / ${live.horizon} · score ${live.score}` +
        (live.waiting_for.length ? ` · waiting for seat ${live.waiting_for.join(", ")}` : "") + (live.paused ? " · paused" : "") + ` · ${live.status}`;
      // poll while the game runs and the tab is visible; `visibilitychange` picks a hidden tab's watch up again
      if (live.status === "running" && !document.hidden) state.watchTimer = setTimeout(tick, 300);
      else state.watchTimer = null;
    } catch (error) { showError(error.message); state.watchTimer = null; }
  };
  tick();
}

document.addEventListener("visibilitychange", () => {
  if (!document.hidden && state.watch !== null && state.watchTimer === null) watch(state.watch);
});

function showFrame(i) {
  const r = state.replay;
  const f = r.frames[i];
  drawSnapshot($("replay"), r.layout.grid, f.snapshot, -1, r.seat_kinds, 480, 320);
  $("replay-info").textContent = `step ${f.t} / ${r.frames.length - 1} · score ${f.score}`;
  $("replay-scrub").value = i;
}

$("replay-load").addEventListener("click", async () => {
  try {
    state.replay = await api(`/api/admin/games/${Number($("replay-game").value)}/replay`);
    $("replay-scrub").max = state.replay.frames.length - 1; showFrame(0);
  } catch (error) { showError(error.message); }
});
$("replay-scrub").addEventListener("input", (e) => state.replay && showFrame(Number(e.target.value)));
$("replay-play").addEventListener("click", () => {
  if (!state.replay) return;
  if (state.replayTimer) { clearInterval(state.replayTimer); state.replayTimer = null; $("replay-play").textContent = "Play"; return; }
  $("replay-play").textContent = "Pause";
  state.replayTimer = setInterval(() => {
    const i = Number($("replay-scrub").value) + 1;
    if (i >= state.replay.frames.length) { clearInterval(state.replayTimer); state.replayTimer = null; $("replay-play").textContent = "Play"; return; }
    showFrame(i);
  }, 150);
});

start();
