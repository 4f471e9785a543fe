import { test } from "node:test";
import assert from "node:assert/strict";
import { connect, retryDelay, DEFAULT_HEARTBEAT_S, SILENT_BEATS } from "../js/net.js";

/** A clock whose timers run only when the test advances it. */
function fakeClock() {
  let now = 0;
  let nextId = 1;
  const timers = new Map();
  return {
    setTimeout: (fn, ms) => { const id = nextId++; timers.set(id, { at: now + ms, fn }); return id; },
    clearTimeout: (id) => { timers.delete(id); },
    advance(ms) {
      const end = now + ms;
      for (;;) {
        const due = [...timers.entries()].filter(([, t]) => t.at <= end).sort((a, b) => a[1].at - b[1].at)[0];
        if (!due) break;
        timers.delete(due[0]);
        now = due[1].at;
        due[1].fn();
      }
      now = end;
    },
  };
}

/** WebSocket stand-ins that record what the client sends; the test plays the server. */
function fakeSockets() {
  const made = [];
  class FakeSocket {
    constructor(url) { this.url = url; this.readyState = 0; this.sent = []; this.listeners = {}; made.push(this); }
    addEventListener(type, fn) { (this.listeners[type] ??= []).push(fn); }
    emit(type, event = {}) { for (const fn of this.listeners[type] ?? []) fn(event); }
    send(text) { this.sent.push(JSON.parse(text)); }
    close() { this.readyState = 3; this.isClosedByClient = true; }
    // the server's side
    accept() { this.readyState = 1; this.emit("open"); }
    deliver(msg) { this.emit("message", { data: JSON.stringify(msg) }); }
    hangUp() { this.readyState = 3; this.emit("close"); }
  }
  return { FakeSocket, made };
}

const WELCOME = { type: "welcome", game_id: 1, seat: 0, n_seats: 2, layout: { name: "x", grid: ["X"] }, horizon: 5,
  seat_kinds: ["human", "agent"], heartbeat_s: 2 };

function setup(handlers = {}) {
  const clock = fakeClock();
  const { FakeSocket, made } = fakeSockets();
  const seen = { connection: [], fatal: [], state: [] };
  const game = connect("ws://test/ws", "tok", {
    connection: (up) => seen.connection.push(up), fatal: (msg) => seen.fatal.push(msg.code),
    state: (msg) => seen.state.push(msg.t), welcome: () => {}, pong: () => {}, ...handlers,
  }, { WebSocket: FakeSocket, setTimeout: clock.setTimeout, clearTimeout: clock.clearTimeout });
  return { clock, made, seen, game };
}

test("hello on open, then a ping every heartbeat_s from the welcome", () => {
  const { clock, made, seen } = setup();
  made[0].accept();
  assert.deepEqual(made[0].sent, [{ type: "hello", seat_token: "tok", protocol_version: 1 }]);
  made[0].deliver(WELCOME);
  assert.deepEqual(seen.connection, [true]);
  clock.advance(1999);
  assert.equal(made[0].sent.length, 1);
  made[0].deliver({ type: "pong" });
  clock.advance(1);
  assert.deepEqual(made[0].sent.at(-1), { type: "ping" });
  for (let i = 0; i < 5; i++) { made[0].deliver({ type: "pong" }); clock.advance(2000); }
  assert.equal(made[0].sent.filter((m) => m.type === "ping").length, 6);
  assert.equal(made.length, 1, "a socket that answers is kept");
});

test("a socket silent for three heartbeats is closed and replaced, with backoff", () => {
  const { clock, made, seen } = setup();
  made[0].accept();
  made[0].deliver(WELCOME);
  clock.advance(SILENT_BEATS * 2000 - 1);
  assert.equal(made.length, 1);
  clock.advance(1);
  assert.ok(made[0].isClosedByClient, "the dead socket is closed by the client");
  assert.deepEqual(seen.connection, [true, false]);
  clock.advance(retryDelay(0));
  assert.equal(made.length, 2, "a new socket after the first backoff");
  made[1].accept();
  assert.equal(made[1].sent[0].type, "hello");
  made[0].hangUp(); // the old socket's late close changes nothing
  assert.equal(made.length, 2);
  made[1].deliver({ ...WELCOME });
  made[1].deliver({ type: "state", t: 3 });
  assert.deepEqual(seen.state, [3]);
});

test("a socket that never opens is given up after three default heartbeats", () => {
  const { clock, made } = setup();
  clock.advance(SILENT_BEATS * DEFAULT_HEARTBEAT_S * 1000);
  assert.ok(made[0].isClosedByClient);
  clock.advance(retryDelay(0));
  assert.equal(made.length, 2);
});

test("reconnects back off 0.5, 1, 2, 4, 8, 8 s and reset after a welcome", () => {
  assert.deepEqual([0, 1, 2, 3, 4, 5, 9].map(retryDelay), [500, 1000, 2000, 4000, 8000, 8000, 8000]);
  const { clock, made } = setup();
  made[0].hangUp();
  clock.advance(499);
  assert.equal(made.length, 1);
  clock.advance(1);
  made[1].hangUp();
  clock.advance(999);
  assert.equal(made.length, 2);
  clock.advance(1);
  assert.equal(made.length, 3);
  made[2].accept();
  made[2].deliver(WELCOME);
  made[2].hangUp();
  clock.advance(500);
  assert.equal(made.length, 4, "the welcome reset the backoff");
});

for (const code of ["bad_token", "bad_hello", "bad_version", "not_joined"]) {
  test(`error ${code} is reported once and stops the reconnect loop`, () => {
    const { clock, made, seen } = setup();
    made[0].accept();
    made[0].deliver({ type: "error", code, message: "no" });
    made[0].hangUp();
    clock.advance(60_000);
    assert.deepEqual(seen.fatal, [code]);
    assert.equal(made.length, 1);
    assert.deepEqual(seen.connection, [], "no 'reconnecting' notice for a refusal");
  });
}

test("other errors are ordinary messages; superseded and close() stop reconnecting", () => {
  const errors = [];
  const { clock, made, seen } = setup({ error: (msg) => errors.push(msg.code) });
  made[0].accept();
  made[0].deliver({ type: "error", code: "step_not_open", message: "" });
  assert.deepEqual([errors, seen.fatal], [["step_not_open"], []]);
  made[0].deliver({ type: "superseded" });
  made[0].hangUp();
  clock.advance(60_000);
  assert.equal(made.length, 1);

  const other = setup();
  other.made[0].accept();
  other.game.close();
  other.clock.advance(60_000);
  assert.equal(other.made.length, 1);
  assert.ok(other.made[0].isClosedByClient);
});

test("wake() reconnects at once while the link is down", () => {
  const { clock, made, game } = setup();
  made[0].accept();
  made[0].deliver(WELCOME);
  game.wake();
  assert.equal(made.length, 1, "a live link is left alone");
  made[0].hangUp(); // a retry is due in 0.5 s
  clock.advance(100);
  game.wake();
  assert.equal(made.length, 2);
  clock.advance(1000);
  assert.equal(made.length, 2, "the pending retry was cancelled, not run as well");
});
