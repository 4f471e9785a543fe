// The experimenter page: login (session cookie), runs, links, live monitor with controls and seat liveness, audit
// log, spectator, the run's games to replay (joint actions, their sources and events by step),
// summary, export and release. Everything goes through /api/admin/*; the server audits every action. No globals.
import { el } from "./dom.js";
import { drawSnapshot } from "./game.js";

const $ = (id) => document.getElementById(id);
const state = { run: null, runs: [], watch: null, watchTimer: null, replay: null, replayTimer: null, ticks: 0 };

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
  $("release").href = `/api/admin/runs/${state.run.id}/release`;
  $("release-all").href = `/api/admin/runs/${state.run.id}/release?include_pilot=true&include_excluded=true`;
  $("completions").href = `/api/admin/runs/${state.run.id}/completions`;
  state.ticks = 0;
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

/** How the page names a seat: people by seat number as participants know them (P1, P2, ...), the AI as "AI". */
function seatLabel(seat, kind) { return kind === "agent" ? "AI" : `P${seat + 1}`; }

function share(x) { return x === null || x === undefined ? "–" : `${Math.round(100 * x)}%`; }

function seconds(s) { return s < 90 ? `${Math.round(s)} s` : `${Math.round(s / 60)} min`; }

/** A human seat's liveness: "P1 online · last frame 2 s ago", "P1 offline 35 s", "P1 absent". */
function liveness(seat) {
  const name = seatLabel(seat.seat, "human");
  const known = seat.last_seen_s !== null && seat.last_seen_s !== undefined;
  if (seat.connected) return `${name} online${known ? ` · last frame ${seconds(seat.last_seen_s)} ago` : ""}`;
  if (seat.absent) return `${name} absent${known ? ` (offline ${seconds(seat.last_seen_s)})` : ""}`;
  return `${name} offline${known ? ` ${seconds(seat.last_seen_s)}` : ""}`;
}

/** An agent still choosing after half a second (an LLM partner takes seconds a step), or "". */
function agentWait(game) {
  const seats = game.agents_waiting ?? [];
  if (!seats.length || (game.step_open_s ?? 0) < 0.5) return "";
  const kinds = game.seat_kinds ?? [];
  return ` · ${seats.map((s) => seatLabel(s, kinds[s])).join(", ")} thinking for ${game.step_open_s.toFixed(1)} s`;
}

/** The monitor's lines for a game: only a running game waits for anyone; each human seat's liveness below. */
function gameLines(game) {
  if (!game) return ["–"];
  const head = `${game.layout} · ${game.partner} · step ${game.t} · points ${game.points ?? game.score}`;
  if (game.status !== "running") return [`${head} · ${game.status}`];
  if (game.live === false) return [`${head} · not loaded: it goes on when a participant reconnects`];
  const kinds = game.seat_kinds ?? [];
  const waiting = game.waiting_for?.length ? ` · waiting for ${game.waiting_for.map((s) => seatLabel(s, kinds[s])).join(", ")}` : "";
  const seats = (game.seats ?? []).filter((s) => s.kind === "human").map(liveness);
  const paused = game.paused ? ` · PAUSED${game.pause_reason ? `: ${game.pause_reason}` : ""}` : "";
  return [`${head}${waiting}${agentWait(game)}${paused}`, ...(seats.length ? [seats.join(" · ")] : [])];
}

function gameCell(game) {
  const [first, ...rest] = gameLines(game);
  return el("td", {}, first, ...rest.map((line) => el("div", { class: "small", text: line })));
}

function button(text, onclick) { return el("button", { type: "button", class: "quiet", text, onclick }); }

/** Ask for a reason and act on it; an empty answer says that a reason is needed (Cancel does nothing). */
function withReason(question, action) {
  const reason = prompt(question);
  if (reason === null) return;
  if (!reason.trim()) { showError("Nothing was done: a reason is needed."); return; }
  action(reason.trim());
}

/** A participant's progress: the phase reached; one whose session ended early (their page shows its end) did not finish. */
function progressText(p) {
  if (p.status === "active" || p.status === "complete") return `${p.phase} (${p.phase_index + 1}/${p.n_phases})`;
  return "ended early";
}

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
        ? button(`Replace ${seatLabel(seat, kind)} with an agent`, () => confirm(`Give ${seatLabel(seat, kind)}'s seat in game ${t.game.game_id} to an agent for the rest of the study? The participant's session ends.`)
          && act(`/api/admin/games/${t.game.game_id}/replace`, { seat })) : null).filter(Boolean)] : [];
    if (t.status === "active") controls.push(button("End team", () => withReason("Why end this team?", (reason) => act(`/api/admin/teams/${t.id}/end`, { reason }))));
    return el("tr", {}, el("td", { text: t.id }), el("td", { text: t.condition }), el("td", { text: `${t.order.join(" → ")} (${t.slot})` }),
      el("td", { text: t.status }), el("td", { text: `${t.games_done} / ${t.n_games}` }), gameCell(t.game), el("td", {}, ...controls));
  }));
  $("participants").tBodies[0].replaceChildren(...data.participants.map((p) => {
    const controls = [
      p.game ? button("Watch", () => watch(p.game.game_id)) : null,
      button(p.is_pilot ? "Unmark pilot" : "Mark pilot", () => act(`/api/admin/participants/${p.id}/pilot`, { is_pilot: !p.is_pilot })),
      p.excluded ? null : button("Exclude", () => withReason(`Why exclude ${p.code}?`, (reason) => act(`/api/admin/participants/${p.id}/exclude`, { reason }))),
      p.status === "withdrawn" ? button("Delete data", () => confirm(`Delete ${p.code}'s data?`) && act(`/api/admin/participants/${p.id}/delete`)) : null,
      button("Note", () => { const text = prompt(`Note about ${p.code}`); if (text) act(`/api/admin/runs/${state.run.id}/notes?target=${encodeURIComponent(p.code)}`, { text }); }),
    ].filter(Boolean);
    const reason = p.excluded?.startsWith(`${p.status}: `) ? p.excluded.slice(p.status.length + 2) : p.excluded;
    const status = p.status + (p.is_pilot ? " · pilot" : "") + (p.excluded ? ` · excluded: ${reason}` : "");
    return el("tr", {}, el("td", { text: p.code }), el("td", { text: p.condition }), el("td", { text: p.team_id ?? "–" }),
      el("td", { text: progressText(p) }), el("td", { text: status }),
      el("td", { text: p.is_online ? "online" : "offline" }), el("td", { text: p.last_seen_at ? new Date(p.last_seen_at).toLocaleTimeString() : "–" }),
      gameCell(p.game), el("td", {}, ...controls));
  }));
  $("notes").replaceChildren(...data.notes.map((n) => el("li", { text: `${new Date(n.at).toLocaleString()} · ${n.target}: ${n.text}` })));
  $("rule").textContent = run.abandon_after_s ? `A unit silent for ${seconds(run.abandon_after_s)} is abandoned by the server and its slot goes to the next unit.`
    : "Units never time out (the config has no abandon_after_s).";
  $("log").replaceChildren(...data.log.map((a) => el("li", { class: a.by === "server" ? "server" : "",
    text: `${new Date(a.at).toLocaleString()} · ${a.action}${a.target ? ` · ${a.target}` : ""}${a.reason ? ` · ${a.reason}` : ""}${a.by === "server" ? " (server)" : ""}` })));
  if (state.ticks++ % 5 === 0) loadGames(); // the replay list: at once, then every 10 s
  const summary = await api(`/api/admin/runs/${state.run.id}/summary`);
  $("summary").tBodies[0].replaceChildren(...summary.map((s) => el("tr", {}, el("td", { text: s.condition }),
    el("td", { text: s.layout.replaceAll("_", " ") }), el("td", { text: s.partner }), el("td", { text: s.games_done }),
    el("td", { text: s.units }), el("td", { text: `${s.mean_points.toFixed(1)}${s.sem_points === null ? "" : ` ± ${s.sem_points.toFixed(1)}`}` }),
    el("td", { text: s.mean_score.toFixed(1) }), el("td", { text: share(s.ai_share) }), el("td", { text: share(s.human_idle) }),
    el("td", { text: s.hand_offs.toFixed(1) }))));
}

function watch(gameId) {
  state.watch = gameId;
  clearTimeout(state.watchTimer);
  const tick = async () => {
    if (state.watch !== gameId) return;
    try {
      const live = await api(`/api/admin/games/${gameId}/live`);
      drawSnapshot($("watch"), live.layout.grid, live.snapshot, -1, live.seat_kinds, 480, 320);
      const seats = (live.seats ?? []).filter((s) => s.kind === "human").map(liveness);
      $("watch-info").textContent = `Game ${gameId} · ${live.layout.name} · step ${live.t} / ${live.horizon} · points ${live.points ?? live.score}` +
        (live.waiting_for.length ? ` · waiting for ${live.waiting_for.map((s) => seatLabel(s, live.seat_kinds[s])).join(", ")}` : "") +
        (live.status === "running" ? agentWait(live) : "") +
        ` · ${live.status === "running" && live.paused ? "paused" : live.status}` + (seats.length ? ` · ${seats.join(" · ")}` : "");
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

const ACTIONS = ["↑ north", "↓ south", "→ east", "← west", "stay", "interact"];
const SOURCES = { human: "human", agent: "agent", timeout_fill: "timeout: STAY", absent_fill: "absent: STAY" };

/**
 * Who sat where in a replayed game, step by step. The game's seats say who sits there now; a human seat handed to
 * an agent (a `replaced` event) was a person's until that step, and is named by its person's label throughout.
 */
function replaySeats(replay) {
  const since = {}; // seat -> [step, index of its replaced event]
  replay.events.forEach((e, index) => {
    if (e.kind === "replaced" && e.seat !== null && e.seat !== undefined) since[e.seat] ??= [e.t, index];
  });
  const original = replay.seat_kinds.map((kind, seat) => (seat in since ? "human" : kind));
  const name = (seat, isAgent) => {
    const base = seatLabel(seat, original[seat]);
    return isAgent ? `${base} (an agent since step ${since[seat][0]})` : base;
  };
  return {
    /** The seat kinds of frame t: a handed-over seat is an agent's from the step it was handed over. */
    kinds: (t) => original.map((kind, seat) => (seat in since && t >= since[seat][0] ? "agent" : kind)),
    /** A seat's name in the action that led to frame t. */
    label: (seat, t) => name(seat, seat in since && t >= since[seat][0]),
    /** A seat's name in event `index` of the list: the events after its replaced event are the agent's. */
    eventLabel: (seat, index) => name(seat, seat in since && index > since[seat][1]),
  };
}

/** The joint action that led to a frame, seat by seat with its source: "P1 ↑ north (human) · AI interact (agent)". */
function jointAction(frame, seats) {
  return frame.actions.map((a, seat) => `${seats.label(seat, frame.t)} ${ACTIONS[a] ?? a} ` +
    `(${SOURCES[frame.sources?.[seat]] ?? frame.sources?.[seat] ?? "?"})`).join(" · ");
}

/** An event as a line: "step 12 · P2 disconnected", "step 30 · P1 paused: grace period of 20 s ran out". */
function eventText(event, seats, index) {
  const who = event.seat === null || event.seat === undefined ? "" : `${seats.eventLabel(event.seat, index)} `;
  return `step ${event.t} · ${who}${event.kind}${event.detail ? `: ${event.detail}` : ""}`;
}

async function loadGames() {
  if (!state.run) return;
  let games;
  try { games = await api(`/api/admin/runs/${state.run.id}/games`); } catch (error) { showError(error.message); return; }
  $("games").tBodies[0].replaceChildren(...games.map((g) => {
    const where = g.kind === "practice" ? "practice" : `block ${g.block + 1} · kitchen ${g.position + 1}`;
    const load = el("button", { type: "button", class: "quiet", text: `Replay game ${g.game_id}`, onclick: () => loadReplay(g.game_id) });
    return el("tr", { class: state.replay?.game_id === g.game_id ? "current" : false }, el("td", { text: g.game_id }),
      el("td", { text: g.participants.join(", ") || "–" }), el("td", { text: where }), el("td", { text: g.layout }),
      el("td", { text: g.kind === "practice" ? "practice partner" : g.partner }),
      el("td", { text: g.status === "finished" ? "finished" : `${g.status} (${g.steps ? "partial" : "no steps yet"})` }), el("td", { text: `${g.steps} / ${g.horizon}` }),
      el("td", { text: g.points }), el("td", {}, load));
  }));
  $("games-none").hidden = games.length > 0;
}

async function loadReplay(gameId) {
  try {
    stopReplay();
    state.replay = await api(`/api/admin/games/${gameId}/replay`);
    const r = state.replay;
    r.seats = replaySeats(r);
    $("replay-scrub").max = r.frames.length - 1;
    $("replay-ticks").replaceChildren(...[...new Set(r.events.map((e) => e.t))].map((t) => el("option", { value: t })));
    $("replay-events").replaceChildren(...r.events.map((e, index) => el("li", {}, el("button", { type: "button", class: "link",
      "data-t": e.t, text: eventText(e, r.seats, index), onclick: () => showFrame(Math.min(e.t, r.frames.length - 1)) }))));
    $("replay-events-none").hidden = r.events.length > 0;
    const last = r.frames.length - 1;
    $("replay-measures").tBodies[0].replaceChildren(...(r.measures ?? []).map((m) => el("tr", {},
      el("td", { text: r.seats.label(m.seat, last) }), el("td", { text: m.chain }),
      el("td", { text: m.share === null ? "–" : `${Math.round(100 * m.share)}%` }), el("td", { text: m.served }),
      el("td", { text: `${m.hand_offs_given} / ${m.hand_offs_received}` }),
      el("td", { text: `${Math.round(100 * m.idle)}%` }), el("td", { text: m.noop_interacts }))));
    $("replay-title").textContent = `Game ${r.game_id} · ${r.layout.name} · ${r.status} · ${r.frames.length - 1} of ${r.horizon} steps stored`;
    $("replay-view").hidden = false;
    showFrame(0);
    loadGames();
  } catch (error) { showError(error.message); }
}

function showFrame(i) {
  const r = state.replay;
  const f = r.frames[i];
  drawSnapshot($("replay"), r.layout.grid, f.snapshot, -1, r.seats.kinds(f.t), 480, 320);
  $("replay-info").textContent = `step ${f.t} / ${r.frames.length - 1} · points ${f.points ?? f.score} · score with shaping ${f.score}`;
  $("replay-action").textContent = f.actions ? `Step ${f.t - 1} → ${f.t}: ${jointAction(f, r.seats)}` : "Start of the game.";
  const here = r.events.map((e, index) => [e, index]).filter(([e]) => e.t === f.t);
  $("replay-here").textContent = here.length ? `At this step: ${here.map(([e, index]) => eventText(e, r.seats, index)).join("; ")}` : "";
  for (const item of $("replay-events").querySelectorAll("button")) item.classList.toggle("here", Number(item.dataset.t) === f.t);
  $("replay-scrub").value = i;
}

function stopReplay() {
  clearInterval(state.replayTimer); state.replayTimer = null; $("replay-play").textContent = "Play";
}

$("games-refresh").addEventListener("click", loadGames);
$("replay-scrub").addEventListener("input", (e) => state.replay && showFrame(Number(e.target.value)));
$("replay-prev").addEventListener("click", () => state.replay && showFrame(Math.max(0, Number($("replay-scrub").value) - 1)));
$("replay-next").addEventListener("click", () => state.replay && showFrame(Math.min(state.replay.frames.length - 1, Number($("replay-scrub").value) + 1)));
$("replay-play").addEventListener("click", () => {
  if (!state.replay) return;
  if (state.replayTimer) { stopReplay(); return; }
  $("replay-play").textContent = "Pause";
  state.replayTimer = setInterval(() => {
    const i = Number($("replay-scrub").value) + 1;
    if (i >= state.replay.frames.length) { stopReplay(); return; }
    showFrame(i);
  }, 150);
});

start();
