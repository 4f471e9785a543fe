// One game on a page: connects a seat token, draws each state, sends one key per step. Used by play.html and
// the study pages. `startGame` returns { close } and removes its key and resize handlers when closed.
import { connect } from "./net.js";
import { fitTile, frame, paint } from "./render.js";
import { routeKey } from "./input.js";
import { legendElement } from "./legend.js";
import { fatalText, gameOverText, scoreText, seatName, seatRole } from "./texts.js";

function setText(node, text) { if (node) node.textContent = text; } // never parse server text as HTML

/** Size the canvas for `size`-pixel tiles (sharp on high-density screens) and draw one snapshot. */
function drawAt(canvas, grid, snapshot, mySeat, seatKinds, size) {
  const ratio = globalThis.devicePixelRatio || 1;
  const w = size * grid[0].length, h = size * grid.length;
  if (canvas.width !== Math.round(w * ratio) || canvas.height !== Math.round(h * ratio)) {
    canvas.width = Math.round(w * ratio);
    canvas.height = Math.round(h * ratio);
  }
  canvas.style.width = `${w}px`;
  canvas.style.height = `${h}px`;
  const ctx = canvas.getContext("2d");
  ctx.setTransform(ratio, 0, 0, ratio, 0, 0);
  paint(ctx, frame({ grid }, snapshot, mySeat, seatKinds, size));
}

/** Fit the canvas to the layout and draw one snapshot (also used by the admin's spectator and replay views). */
export function drawSnapshot(canvas, grid, snapshot, mySeat, seatKinds, maxW = 720, maxH = 480) {
  drawAt(canvas, grid, snapshot, mySeat, seatKinds, fitTile(grid, maxW, maxH, 16, 96));
}

/**
 * The box the kitchen may fill [px]: across, what its row leaves beside the side panels (the container's width
 * outside a row); down, the window's height below the canvas's top less `reserveBelow` for what follows it (help
 * line, buttons), so the whole game fits without scrolling.
 */
function kitchenBox(view) {
  const canvas = view.canvas;
  const row = canvas.closest(".play-row");
  let width = canvas.parentElement?.clientWidth ?? 720;
  let below = 0; // a narrow window's grid (site.css) puts the legend under the kitchen, across the row
  if (row) {
    const style = getComputedStyle(row);
    const gap = parseFloat(style.columnGap) || 0;
    const others = [...row.children].filter((child) => !child.contains(canvas));
    const isGrid = style.display === "grid";
    const under = isGrid ? others.filter((child) => getComputedStyle(child).gridColumnStart === "1") : [];
    const beside = others.filter((child) => !under.includes(child));
    const besideWidth = isGrid ? Math.max(0, ...beside.map((child) => child.offsetWidth + gap)) : // one column
      beside.reduce((sum, child) => sum + child.offsetWidth + gap, 0);
    width = row.clientWidth - besideWidth;
    below = under.reduce((sum, child) => sum + child.offsetHeight + (parseFloat(style.rowGap) || 0), 0);
  }
  const top = canvas.getBoundingClientRect().top + window.scrollY;
  const border = canvas.offsetWidth - canvas.clientWidth;
  return { maxW: view.maxW ?? width - border,
    maxH: view.maxH ?? window.innerHeight - top - border - below - (view.reserveBelow ?? 90) };
}

/** Move the focus off a button or link (onto the kitchen), so Space and Enter cannot press it by accident. */
function parkFocus(canvas) {
  const active = document.activeElement;
  if (active && active !== canvas && (active.tagName === "BUTTON" || active.tagName === "A")) canvas.focus({ preventScroll: true });
}

/**
 * @param {{canvas: HTMLCanvasElement, status?: Element, step?: Element, score?: Element, notice?: Element, who?: Element,
 *   legend?: Element, maxW?: number, maxH?: number, reserveBelow?: number}} view the page's elements; maxW and maxH
 *   bound the kitchen's size [px] (default: the container's width and the window's height, see `kitchenBox`)
 * @param {string} token seat token
 * @param {{onOver?: (msg: object) => void, onPaused?: (msg: object) => void, onResumed?: () => void,
 *   onFatal?: (msg: object) => void, onWelcome?: (msg: object) => void, onState?: (before: object | null, after: object, welcome: object) => void,
 *   teammateName?: (seat: number) => string}} hooks onState sees each new state with the one before it
 */
export function startGame(view, token, hooks = {}) {
  let welcome = null;
  let current = null; // last state message
  let sentFor = -1; // the step we already sent an action for
  let phase = "connecting"; // see input.js routeKey
  let overAt = null;
  const name = (seat) => hooks.teammateName?.(seat) ?? seatRole(seat, welcome.seat, welcome.seat_kinds);
  view.canvas.setAttribute("tabindex", "-1"); // focusable by script only: where the focus waits during a game
  parkFocus(view.canvas);

  function draw() {
    if (!welcome || !current) return;
    const { maxW, maxH } = kitchenBox(view);
    drawAt(view.canvas, welcome.layout.grid, current.snapshot, welcome.seat, welcome.seat_kinds, fitTile(welcome.layout.grid, maxW, maxH));
    setText(view.score, scoreText(current.score, current.deliveries));
    setText(view.step, `Step ${current.t} / ${welcome.horizon}`);
    if (phase === "paused" || phase === "closed") return;
    const others = current.waiting_for.filter((seat) => seat !== welcome.seat);
    if (current.t >= welcome.horizon) setText(view.status, gameOverText(current.score, current.deliveries));
    else if (current.waiting_for.includes(welcome.seat) && sentFor !== current.t) setText(view.status, "Your move");
    else if (others.length) setText(view.status, `Waiting for ${others.map(name).join(", ")}`);
    else if (sentFor === current.t) agentsSoon(current.t);
  }

  // every person has moved: the step waits for the agents. A trained one answers within milliseconds, an LLM
  // partner in seconds; say so only when it takes a while, so the line does not flicker at every step
  let agentTimer = null;
  function agentsSoon(t) {
    clearTimeout(agentTimer);
    agentTimer = setTimeout(() => {
      if (phase === "running" && current?.t === t && sentFor === t) setText(view.status, "Waiting for the AI partner");
    }, 400);
  }

  function over(score, deliveries) {
    if (phase === "over") return;
    phase = "over";
    overAt = performance.now();
    parkFocus(view.canvas);
    if (welcome) setText(view.step, `Step ${welcome.horizon} / ${welcome.horizon}`);
    setText(view.score, scoreText(score, deliveries));
    setText(view.status, gameOverText(score, deliveries));
  }

  const url = `${location.protocol === "https:" ? "wss" : "ws"}://${location.host}/ws`;
  const game = connect(url, token, {
    connection: (up) => { if (view.notice) view.notice.hidden = up; },
    fatal: (msg) => {
      phase = "closed";
      if (view.notice) view.notice.hidden = true;
      view.canvas.hidden = true;
      setText(view.status, fatalText(msg.code));
      hooks.onFatal?.(msg);
    },
    welcome: (msg) => {
      welcome = msg;
      // a new connection: an action sent before it counts only if the server still has it (its next state says
      // so by not waiting for this seat); a restarted server that lost it waits for it again, so it may be sent
      sentFor = -1;
      const others = msg.seat_kinds.map((kind, seat) => seat === msg.seat ? null :
        `${seatName(seat)}: ${kind === "agent" ? "the AI partner" : "your human teammate"}`).filter(Boolean);
      setText(view.who, `You are ${seatName(msg.seat)}, the chef with the black ring${others.length ? ` · ${others.join(" · ")}` : ""}.`);
      const narrow = window.matchMedia?.("(max-width: 900px)").matches; // site.css lays the legend out across
      view.legend?.replaceChildren(legendElement(msg.seat, msg.seat_kinds, narrow ? 22 : 30));
      hooks.onWelcome?.(msg);
    },
    state: (msg) => {
      const before = current;
      current = msg;
      if (phase === "connecting") phase = "running";
      draw();
      if (welcome) hooks.onState?.(before, msg, welcome);
      if (welcome && msg.t >= welcome.horizon) over(msg.score, msg.deliveries);
    },
    ack: () => {},
    pong: () => {},
    game_over: (msg) => {
      over(msg.score, msg.deliveries);
      setText(view.status, gameOverText(msg.score, msg.deliveries));
      hooks.onOver?.(msg);
    },
    paused: (msg) => { if (phase !== "over") phase = "paused"; setText(view.status, `Paused: ${msg.reason}`); hooks.onPaused?.(msg); },
    // the server sends the open step again after a resume: an action refused while paused is sent again
    resumed: () => { if (phase === "paused") phase = "running"; sentFor = -1; setText(view.status, "Resumed"); hooks.onResumed?.(); },
    superseded: () => { phase = "closed"; setText(view.status, "This game continues in another tab."); },
    error: (msg) => {
      if (msg.code !== "paused") { console.warn(msg.code, msg.message); return; }
      sentFor = -1; // refused: sent again after the resume
      if (phase === "running") { phase = "paused"; setText(view.status, "Paused: the game waits"); } // e.g. joined while paused
    },
  });

  const keyState = () => ({ phase, overAt,
    canAct: !!current && !!welcome && sentFor !== current.t && current.waiting_for.includes(welcome.seat) });
  const press = (event) => ({ key: event.key, ctrlKey: event.ctrlKey, altKey: event.altKey, metaKey: event.metaKey,
    isTextField: event.target instanceof HTMLInputElement || event.target instanceof HTMLTextAreaElement || event.target instanceof HTMLSelectElement });
  const onKey = (event) => {
    const decision = routeKey(press(event), keyState(), performance.now());
    if (decision.route === "pass") return;
    event.preventDefault();
    event.stopPropagation();
    if (decision.route === "act" && event.type === "keydown") {
      sentFor = current.t;
      game.sendAction(current.t, decision.action);
      draw();
    }
  };
  const onResize = () => draw();
  // a notice shown above the kitchen (pause, reconnecting) moves it down: fit it again
  const layoutWatch = typeof ResizeObserver === "function" ? new ResizeObserver(onResize) : null;
  layoutWatch?.observe(view.canvas.closest("section, main") ?? document.body);
  const onWake = () => { if (document.visibilityState === "visible") game.wake(); };
  // capture phase: the game sees its keys before a focused button does (Enter clicks on keydown, Space on keyup)
  window.addEventListener("keydown", onKey, true);
  window.addEventListener("keyup", onKey, true);
  window.addEventListener("resize", onResize);
  window.addEventListener("online", onWake);
  document.addEventListener("visibilitychange", onWake);
  return {
    close: () => {
      phase = "closed";
      window.removeEventListener("keydown", onKey, true);
      window.removeEventListener("keyup", onKey, true);
      window.removeEventListener("resize", onResize);
      layoutWatch?.disconnect();
      window.removeEventListener("online", onWake);
      document.removeEventListener("visibilitychange", onWake);
      game.close();
    },
  };
}
