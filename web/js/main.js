// Wires net, render and input together for play.html. No globals: everything lives in this closure.
import { connect } from "./net.js";
import { frame, paint } from "./render.js";
import { actionForKey } from "./input.js";

const params = new URLSearchParams(location.search);
const token = params.get("token");
const canvas = document.getElementById("kitchen");
const ctx = canvas.getContext("2d");
const status = document.getElementById("status");
const score = document.getElementById("score");
const step = document.getElementById("step");
const notice = document.getElementById("notice");
const who = document.getElementById("who");

let welcome = null;
let current = null; // last state message
let sentFor = -1; // the step we already sent an action for

function setText(node, text) { node.textContent = text; } // textContent: nothing the server sends is parsed as HTML

function draw() {
  if (!welcome || !current) return;
  const size = Math.floor(Math.min(720 / welcome.layout.grid[0].length, 480 / welcome.layout.grid.length));
  canvas.width = size * welcome.layout.grid[0].length;
  canvas.height = size * welcome.layout.grid.length;
  paint(ctx, frame(welcome.layout, current.snapshot, welcome.seat, welcome.seat_kinds, size));
  setText(score, `Score ${current.score}`);
  setText(step, `Step ${current.t} / ${welcome.horizon}`);
  const others = current.waiting_for.filter((seat) => seat !== welcome.seat);
  if (current.waiting_for.includes(welcome.seat)) setText(status, "Your move");
  else if (others.length) setText(status, `Waiting for ${others.map((s) => welcome.seat_kinds[s] === "agent" ? "the AI" : `teammate P${s + 1}`).join(", ")}`);
}

if (!token) {
  setText(status, "No seat token in the link. Start a game from the home page.");
} else {
  const url = `${location.protocol === "https:" ? "wss" : "ws"}://${location.host}/ws`;
  const game = connect(url, token, {
    connection: (up) => { notice.hidden = up; },
    welcome: (msg) => {
      welcome = msg;
      setText(who, `You are the chef with the black ring (P${msg.seat + 1}). ` +
        msg.seat_kinds.map((k, s) => `P${s + 1}: ${k === "agent" ? "AI" : "human"}`).join(" · "));
    },
    state: (msg) => { current = msg; draw(); },
    ack: () => {},
    pong: () => {},
    game_over: (msg) => { setText(status, `Game over: score ${msg.score}, ${msg.deliveries} soups delivered`); },
    paused: (msg) => { setText(status, `Paused: ${msg.reason}`); },
    resumed: () => { setText(status, "Resumed"); },
    superseded: () => { setText(status, "This game continues in another tab."); },
    error: (msg) => { console.warn(msg.code, msg.message); },
  });
  document.addEventListener("keydown", (event) => {
    const action = actionForKey(event.key);
    if (action === null || !current || sentFor === current.t || !current.waiting_for.includes(welcome?.seat)) return;
    event.preventDefault();
    sentFor = current.t;
    game.sendAction(current.t, action);
  });
}
