// The participant page: renders the current phase the server describes (GET /api/study/p/<code>) and sends
// answers and "next" back. The protocol lives on the server; this page only draws it. No globals.
import { isBusy, whileBusy } from "./busy.js";
import { tutorialPanel } from "./checklist.js";
import { el } from "./dom.js";
import { startGame } from "./game.js";
import { count } from "./texts.js";
import { answerQueue, itemControls, missingItems, phaseTitle, sliderKey, sliderMiddle } from "./questionnaire.js";

const params = new URLSearchParams(location.search);
const app = document.getElementById("app");
const errorBox = document.getElementById("error");
const where = document.getElementById("where");
const withdrawButton = document.getElementById("withdraw");
let code = params.get("code");
let game = null; // the running game view, closed when the phase changes
let poll = null;
let status = null; // the participant's status as last shown: the heartbeat reloads the page's view when it changes
let shown = null; // the view on screen: a poll redraws only when the phase it describes has changed
const TITLE = document.title;

function showError(message) { errorBox.hidden = !message; errorBox.textContent = message || ""; }

async function api(path, body) {
  const response = await fetch(`/api/study/p/${encodeURIComponent(code)}${path}`, body === undefined ? {} :
    { method: "POST", headers: { "Content-Type": "application/json" }, body: JSON.stringify(body) });
  const data = await response.json().catch(() => ({}));
  if (!response.ok) throw new Error(typeof data.detail === "string" ? data.detail : `error ${response.status}`);
  return data;
}

async function load() {
  try {
    const pid = params.get("PROLIFIC_PID") || params.get("pid");
    render(await api(pid ? `?pid=${encodeURIComponent(pid)}` : ""));
  } catch (error) { codeForm(error.message); }
}

async function next(view, extra = {}) {
  try { showError(""); render(await api("/advance", { phase_index: view.phase.index, ...extra })); }
  catch (error) { showError(error.message); }
}

/** A button that starts or continues something: one request per deliberate click (see busy.js). */
function actionButton(text, task, attrs = {}) {
  return el("button", { type: "button", text, ...attrs, onclick: () => whileBusy(app, task) });
}

function screen(title, ...children) {
  if (game) { game.close(); game = null; }
  if (poll) { clearTimeout(poll); poll = null; }
  document.title = TITLE;
  app.classList.remove("playing");
  app.replaceChildren(el("h1", { text: title, tabindex: "-1" }), ...children);
  app.querySelector("h1").focus();
}

function paragraphs(text) { return text.split(/\n\s*\n/).map((p) => el("p", { text: p.replace(/\s*\n\s*/g, " ") })); }

/**
 * The view the server sends (server/study_views.py `ParticipantView`): a common part, and the fields of the phase's
 * kind, one typedef per kind below, mirroring the view models of server/study_phases.py (a test checks both).
 * @typedef {{code: string, study: string, condition: string, n_humans: number, status: string, phase: Phase, completion?: Completion, teammates?: Teammate[]}} CommonView
 * @typedef {{index: number, total: number, kind: string, name: string, block: number | null, game: number | null, n_blocks: number, n_games: number}} Phase
 * @typedef {{code: string | null, url: string | null, status: string}} Completion
 * @typedef {{phase: string, status: string, is_online: boolean}} Teammate
 * @typedef {{game_id: number, token: string, layout: string, partner: string, horizon: number, is_finished: boolean, deliveries: number, score: number}} StudyGame
 * @typedef {{consent: {text: string, version: string}}} ConsentView
 * @typedef {{instructions: string, length: {n_games: number, horizon: number, practice_horizon: number, min_practice_games: number}}} InstructionsView
 * @typedef {{questions: object[], answers: Object<string, *>}} QuestionsView
 * @typedef {{questionnaire: object, answers: Object<string, *>}} QuestionnaireView
 * @typedef {{practice: {n_played: number, n_finished: number, n_required: number}, game?: StudyGame}} PracticeView
 * @typedef {{waiting: {waited_s: number, limit_s: number, is_matched: boolean}}} WaitingView
 * @typedef {{game: StudyGame}} GameView
 * @typedef {{}} CompleteView
 */

function render(view) {
  where.textContent = `Overcooked study · ${phaseTitle(view.phase)} · step ${view.phase.index + 1} of ${view.phase.total}`;
  withdrawButton.hidden = view.status !== "active";
  status = view.status;
  shown = view;
  if (view.status !== "active") return completion(view);
  PHASES[view.phase.kind](view);
}

function consent(view) {
  const box = el("input", { type: "checkbox", id: "agree" });
  screen("Consent", ...paragraphs(view.consent.text),
    el("p", {}, box, el("label", { for: "agree", text: " I have read this and agree to take part." })),
    el("p", { class: "small", text: `Consent form version ${view.consent.version}` }),
    actionButton("Continue", () => box.checked ? next(view, { consent_version: view.consent.version }) : showError("Please tick the box to agree, or withdraw.")));
}

/** The most characters a free-text answer may hold (the server's `MAX_TEXT`). */
const MAX_TEXT = 2000;

/**
 * Store one answer, after the answers to the same item given before it (see `answerQueue`). An answer the server
 * refuses is kept in `refused` with its reason until a later one is stored, so Continue can say why it waits.
 */
function save(view, saves, id, value, refused = {}) {
  return saves.push(id, async () => {
    try {
      showError("");
      await api("/answer", { phase_index: view.phase.index, item_id: id, value });
      view.answers[id] = value;
      delete refused[id];
    } catch (error) { refused[id] = error.message; showError(error.message); }
  });
}

function questions(view) {
  const saves = answerQueue();
  const refused = {};
  const keep = (id, value) => save(view, saves, id, value, refused);
  const fields = view.questions.map((q) => {
    const id = `q-${q.id}`;
    const saved = view.answers[q.id];
    let input;
    if (q.kind === "choice") {
      input = el("select", { id, required: q.is_required, onchange: (e) => keep(q.id, e.target.value) },
        el("option", { value: "", text: "Choose…" }), ...q.options.map((o) => el("option", { value: o, text: o, selected: saved === o })));
    } else if (q.kind === "number") {
      input = el("input", { id, type: "number", min: q.minimum, max: q.maximum, value: saved ?? "", required: q.is_required,
        onchange: (e) => (e.target.value !== "" ? keep(q.id, Number(e.target.value)) : keep(q.id, null)) });
    } else {
      input = el("textarea", { id, rows: 3, maxlength: MAX_TEXT, required: q.is_required, onchange: (e) => keep(q.id, e.target.value) });
      input.value = saved ?? "";
    }
    return el("p", {}, el("label", { for: id, text: q.label }), el("br"), input);
  });
  screen(phaseTitle(view.phase), ...fields, actionButton("Continue", async () => {
    await saves.idle(); // an answer given just before the click counts
    const reasons = Object.values(refused);
    if (reasons.length) { showError(reasons.join(" ")); return; } // what is in a box but was not stored
    const missing = missingItems(view.questions.filter((q) => q.is_required).map((q) => q.id), view.answers);
    if (missing.length) showError(`Please answer: ${view.questions.filter((q) => missing.includes(q.id)).map((q) => q.label).join("; ")}`);
    else await next(view);
  }));
}

/** How long the study's games are, from the config (so no instructions text can leave it out). */
function lengthText({ length }) {
  const practice = length.min_practice_games
    ? `First play at least ${count(length.min_practice_games, "practice game")} of ${length.practice_horizon} steps. `
    : `Practice games last ${length.practice_horizon} steps. `;
  return `${practice}Then you play ${count(length.n_games, "game")}, each ${length.horizon} steps long. ` +
    "A step passes as soon as every chef has chosen a key, so a game takes as long as the team's pace.";
}

function instructions(view) {
  screen("How to play", ...paragraphs(view.instructions), el("p", { class: "length", text: lengthText(view) }),
    el("p", {}, "Keys: ", el("kbd", { text: "↑ ↓ ← →" }), " or ", el("kbd", { text: "W A S D" }), " move · ",
      el("kbd", { text: "Space" }), " interact · ", el("kbd", { text: "X" }), " stay."),
    actionButton("Continue to practice", () => next(view)));
}

/** What a paused game means for this participant, from the pause reason and the teammates' status. */
function pauseText(view, reason) {
  if ((view.teammates || []).some((t) => t.status !== "active")) {
    return "Your teammate has left the study. The game is paused while the experimenter decides how to go on: " +
      "a computer partner may take over their chef, or your session ends and you get a completion code. Please keep this tab open.";
  }
  if (reason.includes("experimenter")) return "The experimenter has paused the game. Please wait; it will go on from here.";
  return "Your teammate's connection was lost. The game waits for them to come back (or for the experimenter). Please keep this tab open.";
}

/** The teammates' part of a game screen's intro, e.g. " and your human teammate (online)". */
function teammateText(view) {
  const mates = view.teammates || [];
  const active = mates.filter((t) => t.status === "active");
  const gone = mates.some((t) => t.status !== "active" && t.status !== "complete");
  const team = active.length ? ` and your human teammate (${active.map((t) => (t.is_online ? "online" : "offline")).join(", ")})` : "";
  return team + (gone ? ". Your human teammate has left; their chef is played by a computer or waits for the experimenter." : ".");
}

/**
 * The game part of a practice or block screen: status bar, kitchen, legend (and the tutorial beside a practice game).
 * The kitchen fills the room the window leaves it (see game.js `kitchenBox`).
 */
function gameArea(view, onOver, side = []) {
  const pause = el("p", { class: "notice", role: "status", hidden: true });
  const hooks = { onOver,
    onPaused: async (msg) => {
      let now = view;
      try { now = await api(""); } catch { /* keep the last view */ }
      if (now.status !== "active") { render(now); return; }
      pause.textContent = pauseText(now, msg.reason); pause.hidden = false;
    },
    onResumed: () => { pause.hidden = true; },
    onState: (before, after, welcome) => { for (const part of side) part.onState?.(before, after, welcome); } };
  const parts = { status: el("strong", { "aria-live": "polite", text: "Connecting…" }), step: el("span", { text: "Step –" }),
    score: el("span", { text: "Score 0" }), notice: el("p", { class: "notice", role: "alert", hidden: true, text: "Disconnected — reconnecting…" }),
    canvas: el("canvas", { id: "kitchen", width: 640, height: 400, "aria-label": "The kitchen" }),
    legend: el("div", {}), reserveBelow: 96 }; // below the kitchen: the help line and the buttons
  const area = el("section", { class: "game", "aria-label": "game" },
    el("p", { class: "bar" }, parts.step, " · ", parts.score, " · ", parts.status), parts.notice, pause,
    el("div", { class: "play-row" }, el("div", { class: "kitchen" }, parts.canvas),
      ...side.filter((part) => part.element).map((part) => el("aside", { class: "side" }, part.element)),
      el("aside", { class: "side legend-side" }, parts.legend)),
    el("p", { class: "help", text: "Move: arrow keys (or WASD) · Interact: Space · Stay: X. The game moves on once every chef has chosen." }));
  return { area, start: () => { app.classList.add("playing"); game = startGame(parts, view.game.token, hooks); } };
}

function practice(view) {
  const { n_played: played, n_finished: finished, n_required: required } = view.practice;
  const ready = actionButton("I'm ready: start the study", () => next(view));
  const left = (done) => Math.max(0, required - done);
  const hold = el("span", { class: "hold" });
  const holdUntil = (done) => {
    ready.disabled = left(done) > 0;
    hold.textContent = left(done) ? ` Finish ${count(left(done), "more practice game")} to start the study.` : "";
  };
  holdUntil(finished);
  const another = actionButton(played ? "Start another practice game" : "Start a practice game", async () => {
    try { showError(""); render(await api("/practice", {})); } catch (error) { showError(error.message); }
  });
  const how = required ? `Play at least ${count(required, "practice game")}; practise as long as you like.` :
    "Practise as long as you like.";
  if (view.game && !view.game.is_finished) {
    const tutorial = tutorialPanel(`ibts-tutorial-${view.code}`);
    const { area, start } = gameArea(view, () => { another.disabled = false; holdUntil(finished + 1); }, [tutorial]);
    another.disabled = true;
    screen("Practice", el("p", { class: "intro", text: `Practice with a computer partner on the ${view.game.layout.replaceAll("_", " ")} kitchen. ` +
      `${how} This does not count.` }), area, el("p", {}, another, " ", ready, hold));
    start();
  } else {
    screen("Practice", el("p", { text: played ? `You have played ${count(played, "practice game")}. ${how} Then start the study.` :
      `Play a practice game first: a short tutorial beside the kitchen shows how to make a soup. ${how} Then start the study.` }),
    el("p", {}, another, " ", ready, hold));
  }
}

/** Tell a participant who may be in another tab that the team is complete: the tab's title and one short beep. */
function signalMatch(view) {
  document.title = `Teammate found! · ${TITLE}`;
  const key = `ibts-matched-${view.code}`;
  try { if (sessionStorage.getItem(key)) return; sessionStorage.setItem(key, "1"); } catch { /* signal anyway */ }
  const Context = window.AudioContext || window.webkitAudioContext;
  if (!Context) return;
  try {
    const audio = new Context();
    const tone = audio.createOscillator();
    const gain = audio.createGain();
    tone.frequency.value = 880;
    gain.gain.setValueAtTime(0.0001, audio.currentTime);
    gain.gain.exponentialRampToValueAtTime(0.25, audio.currentTime + 0.02);
    gain.gain.exponentialRampToValueAtTime(0.0001, audio.currentTime + 0.35);
    tone.connect(gain).connect(audio.destination);
    tone.addEventListener("ended", () => audio.close());
    tone.start();
    tone.stop(audio.currentTime + 0.4);
  } catch { /* no sound: the title still says it */ }
}

function waiting(view) {
  const online = (view.teammates || []).map((t) => `${t.is_online ? "online" : "offline"}`);
  if (view.waiting.is_matched) {
    screen("Waiting room", el("p", { text: `A teammate has joined (${online.join(", ") || "online"}). You can start.` }),
      actionButton("Start the first game", () => next(view)));
    signalMatch(view);
    return;
  }
  const left = Math.max(0, Math.round(view.waiting.limit_s - view.waiting.waited_s));
  screen("Waiting room", el("p", { text: "Waiting for a teammate to join. Please keep this tab open." }),
    el("p", { class: "small", text: `You: online · teammate: not yet · you have waited ${Math.round(view.waiting.waited_s)} s (at most ${left} s more).` }));
  poll = setTimeout(load, 1500);
}

/** While a block game is on screen: refresh the teammate's status from the participant view every few seconds. */
function watchTeam(view, intro) {
  poll = setTimeout(async () => {
    poll = null;
    let now;
    try { now = await api(""); } catch { watchTeam(view, intro); return; }
    if (shown !== view || isBusy(app)) { if (shown === view) watchTeam(view, intro); return; }
    if (now.status !== view.status || now.phase.index !== view.phase.index) { render(now); return; }
    intro.textContent = `You play with ${view.game.partner}${teammateText(now)}`;
    watchTeam(view, intro);
  }, 4000);
}

function block(view) {
  const title = `${view.game.partner} · kitchen ${view.phase.game + 1} of ${view.phase.n_games}`;
  const go = actionButton("Continue", () => next(view));
  const intro = el("p", { class: "intro", text: `You play with ${view.game.partner}${teammateText(view)}` });
  // not focused: a Space or Enter meant for the last step must not skip the result (see input.js QUIET_AFTER_GAME_MS)
  const { area, start } = gameArea(view, () => { go.hidden = false; });
  if (view.game.is_finished) { // after a reload: the server sends the final state and the result again
    screen(title, intro, el("p", { text: "This game is over." }), area, go);
    start();
    return;
  }
  go.hidden = true;
  screen(title, intro, area, go);
  start();
  if ((view.teammates || []).length) watchTeam(view, intro);
}

/**
 * A 0-100 slider that shows no value until the participant answers: the thumb is hidden and it reads "not answered";
 * a click (also at the middle), a drag or a key answers (see `sliderKey`).
 */
function sliderItem(view, saves, item, saved) {
  let answered = saved !== undefined;
  const out = el("output", { id: `out-${item.id}`, text: answered ? `Your answer: ${saved}` : "Not answered yet" });
  const input = el("input", { type: "range", id: `range-${item.id}`, min: item.min, max: item.max, step: item.step,
    value: saved ?? sliderMiddle(item), class: answered ? null : "unanswered", "aria-label": item.text,
    "aria-describedby": `out-${item.id}`, "aria-valuetext": answered ? String(saved) : "not answered" });
  const answer = (value) => {
    input.value = String(value);
    if (answered && view.answers[item.id] === value) return;
    answered = true;
    input.classList.remove("unanswered");
    input.setAttribute("aria-valuetext", String(value));
    out.textContent = `Your answer: ${value}`;
    box.classList.remove("unanswered");
    save(view, saves, item.id, value);
  };
  input.addEventListener("keydown", (e) => {
    const move = sliderKey(e.key, Number(input.value), answered, item);
    if (move) { e.preventDefault(); answer(move.value); }
  });
  input.addEventListener("change", () => answer(Number(input.value)));
  input.addEventListener("pointerup", () => answer(Number(input.value))); // a click where the value already is
  const box = el("fieldset", { class: answered ? "slider" : "slider unanswered" }, el("legend", { text: item.text }),
    el("div", { class: "range" }, el("span", { text: item.left }), input, el("span", { text: item.right })), out);
  return box;
}

function questionnaire(view) {
  const q = view.questionnaire;
  const saves = answerQueue();
  const items = itemControls(q).map((item) => {
    const saved = view.answers[item.id];
    if (item.kind === "radio") {
      return el("fieldset", { class: "likert" }, el("legend", { text: item.text }),
        ...item.options.map((o) => el("label", {}, el("input", { type: "radio", name: item.id, value: o.value, checked: saved === o.value,
          onchange: () => save(view, saves, item.id, o.value) }), ` ${o.label}`)));
    }
    return sliderItem(view, saves, item, saved);
  });
  screen(q.title, el("p", { text: q.instructions }), ...items,
    actionButton("Continue", async () => {
      await saves.idle(); // an answer given just before the click counts
      const missing = missingItems(q.items.map((i) => i.id), view.answers);
      if (missing.length) showError(`Please answer every question (${missing.length} left).`); else await next(view);
    }),
    el("p", { class: "small", text: q.citation }));
}

function completion(view) {
  const done = view.completion || {};
  const messages = { complete: "You have finished the study. Thank you!", no_match: "We could not find a teammate in time. Thank you for waiting!",
    partial: "The experimenter ended your session early. Thank you!", withdrawn: "You have withdrawn from the study. Nothing more will be recorded.",
    dropped: "You left a game, and your chef was handed to a computer partner so that your team could finish. Your session has ended. Thank you!",
    abandoned: "Your session ended after a long time without activity. Thank you for taking part!" };
  const status = done.status || view.status;
  const parts = [el("p", { text: messages[status] || "This participation is over." })];
  if (done.code) {
    parts.push(el("p", {}, "Your completion code: ", el("strong", { id: "completion-code", text: done.code })));
    parts.push(el("p", { text: status === "complete"
      ? "Enter this code on the recruitment site to be paid."
      : "Enter this code on the recruitment site: it tells the experimenter how far you got, and you are paid for the part you took, as the study's description says." }));
  }
  if (done.url) {
    parts.push(el("p", {}, el("a", { href: done.url, text: "Return to the recruitment site" })));
    setTimeout(() => { location.href = done.url; }, 8000);
  }
  screen("Thank you", ...parts);
}

/** The screen of each phase kind (server/study_phases.py `HANDLERS`; a test checks the two name the same kinds). */
const PHASES = { consent, demographics: questions, final: questions, instructions, practice, waiting, game: block,
  questionnaire, complete: completion };

function codeForm(message) {
  const input = el("input", { id: "code", autocomplete: "off", required: true });
  screen("Overcooked study", el("p", { text: message || "Enter the participant code you were given." }),
    el("form", { onsubmit: (e) => { e.preventDefault(); code = input.value.trim().toUpperCase(); history.replaceState(null, "", `?code=${code}`); load(); } },
      el("label", { for: "code", text: "Participant code " }), input, " ", el("button", { type: "submit", text: "Start" })));
}

withdrawButton.addEventListener("click", async () => {
  if (!confirm("Withdraw from the study? You cannot come back, and the experimenter may delete your data.")) return;
  await whileBusy(withdrawButton.parentElement, async () => {
    try { render(await api("/withdraw", {})); } catch (error) { showError(error.message); }
  });
});

async function enroll() {
  const response = await fetch(`/api/study/runs/${encodeURIComponent(params.get("run"))}/enroll`, { method: "POST",
    headers: { "Content-Type": "application/json" },
    body: JSON.stringify({ condition: params.get("condition"), external_id: params.get("PROLIFIC_PID") || params.get("pid") }) });
  const data = await response.json();
  if (!response.ok) { codeForm(data.detail); return; }
  code = data.code;
  history.replaceState(null, "", `?code=${code}`);
  load();
}

async function heartbeat() {
  if (!code) return;
  try {
    const reply = await (await fetch(`/api/study/p/${encodeURIComponent(code)}/heartbeat`, { method: "POST" })).json();
    if (status === "active" && reply.status && reply.status !== "active") load(); // e.g. the experimenter ended the team
  } catch { /* offline for a moment: the next beat tries again */ }
}
setInterval(heartbeat, 5000);
if (code) load(); else if (params.get("run")) enroll(); else codeForm();
