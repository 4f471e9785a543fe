// One game on a page: connects a seat token, draws each state, sends one key per step. Used by play.html and
// the study pages. `startGame` returns { close } and removes its key handler when closed.
import { connect } from "./net.js";
import { frame, paint } from "./render.js";
import { actionForKey } from "./input.js";

function setText(node, text) { if (node) node.textContent = text; } // never parse server text as HTML

/** Fit the canvas to the layout and draw one snapshot (also used by the admin's spectator and replay views). */
export function drawSnapshot(canvas, grid, snapshot, mySeat, seatKinds, maxW = 720, maxH = 480) {
  const size = Math.floor(Math.min(maxW / grid[0].length, maxH / grid.length));
  canvas.width = size * grid[0].length;
  canvas.height = size * grid.length;
  paint(canvas.getContext("2d"), frame({ grid }, snapshot, mySeat, seatKinds, size));
}

/**
 * @param {{canvas: HTMLCanvasElement, status?: Element, step?: Element, score?: Element, notice?: Element, who?: Element,
 *   maxW?: number, maxH?: number}} view the page's elements; maxW and maxH bound the kitchen's size [px]
 * @param {string} token seat token
 * @param {{onOver?: (msg: object) => void, onPaused?: (msg: object) => void, onResumed?: () => void,
 *   teammateName?: (seat: number) => string}} hooks
 */
export function startGame(view, token, hooks = {}) {
  let welcome = null;
  let current = null; // last state message
  let sentFor = -1; // the step we already sent an action for
  const name = (seat) => hooks.teammateName?.(seat) ?? (welcome.seat_kinds[seat] === "agent" ? "the AI" : `teammate P${seat + 1}`);

  function draw() {
    if (!welcome || !current) return;
    drawSnapshot(view.canvas, welcome.layout.grid, current.snapshot, welcome.seat, welcome.seat_kinds, view.maxW, view.maxH);
    setText(view.score, `Score ${current.score}`);
    setText(view.step, `Step ${current.t} / ${welcome.horizon}`);
    const others = current.waiting_for.filter((seat) => seat !== welcome.seat);
    if (current.waiting_for.includes(welcome.seat)) setText(view.status, "Your move");
    else if (others.length) setText(view.status, `Waiting for ${others.map(name).join(", ")}`);
  }

  const url = `${location.protocol === "https:" ? "wss" : "ws"}://${location.host}/ws`;
  const game = connect(url, token, {
    connection: (up) => { if (view.notice) view.notice.hidden = up; },
    welcome: (msg) => {
      welcome = msg;
      setText(view.who, `You are the chef with the black ring (P${msg.seat + 1}). ` +
        msg.seat_kinds.map((k, s) => `P${s + 1}: ${k === "agent" ? "AI" : (s === msg.seat ? "you" : "human")}`).join(" · "));
    },
    state: (msg) => { current = msg; draw(); },
    ack: () => {},
    pong: () => {},
    game_over: (msg) => {
      if (welcome) setText(view.step, `Step ${welcome.horizon} / ${welcome.horizon}`);
      setText(view.status, `Game over: score ${msg.score}, ${msg.deliveries} soups delivered`);
      hooks.onOver?.(msg);
    },
    paused: (msg) => { setText(view.status, `Paused: ${msg.reason}`); hooks.onPaused?.(msg); },
    // the server sends the open step again after a resume: an action refused while paused is sent again
    resumed: () => { sentFor = -1; setText(view.status, "Resumed"); hooks.onResumed?.(); },
    superseded: () => { setText(view.status, "This game continues in another tab."); },
    error: (msg) => { if (msg.code === "paused") sentFor = -1; else console.warn(msg.code, msg.message); },
  });
  const onKey = (event) => {
    const action = actionForKey(event.key);
    if (action === null || !current || sentFor === current.t || !current.waiting_for.includes(welcome?.seat)) return;
    if (event.target instanceof HTMLInputElement || event.target instanceof HTMLTextAreaElement) return;
    event.preventDefault();
    sentFor = current.t;
    game.sendAction(current.t, action);
  };
  document.addEventListener("keydown", onKey);
  return { close: () => { document.removeEventListener("keydown", onKey); game.close(); } };
}
