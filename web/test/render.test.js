import { test } from "node:test";
import assert from "node:assert/strict";
import { chefColours, fitTile, frame, legendOps, PALETTE } from "../js/render.js";
import { actionForKey, ACTIONS } from "../js/input.js";
import { parseServer, MESSAGE_TYPES } from "../js/net.js";

const layout = { grid: ["XXPXX", "O  2O", "X1  X", "XDXSX"] };
const snapshot = {
  timestep: 3,
  players: [{ pos: [1, 2], orient: 0, held: { name: "onion" } }, { pos: [3, 1], orient: 2, held: null }],
  counter_objects: [{ pos: [0, 2], name: "dish" }],
  pots: [{ pos: [2, 0], status: "cooking", num_onions: 3, num_tomatoes: 0, cooking_tick: 5, cook_time_remaining: 15, is_ready: false }],
};

function deepFreeze(value) {
  if (value && typeof value === "object") { Object.values(value).forEach(deepFreeze); Object.freeze(value); }
  return value;
}

/** Rough box of a drawn text (sans-serif glyphs are about 0.62 em wide). */
function textBox(o) {
  const w = o.text.length * o.size * 0.62, h = o.size;
  return { x0: o.x - w / 2, x1: o.x + w / 2, y0: o.y - h / 2, y1: o.y + h / 2 };
}
const overlaps = (a, b) => a.x0 < b.x1 && b.x0 < a.x1 && a.y0 < b.y1 && b.y0 < a.y1;
const inCell = (box, [x, y], s) => box.x0 >= x * s && box.x1 <= (x + 1) * s && box.y0 >= y * s && box.y1 <= (y + 1) * s;

test("frame is pure: the same snapshot gives the same operations and is not changed", () => {
  const frozen = deepFreeze(structuredClone(snapshot));
  assert.deepEqual(frame(layout, frozen, 0, ["human", "agent"], 40), frame(layout, frozen, 0, ["human", "agent"], 40));
});

test("frame draws every tile, both chefs with their labels, held and counter items and the pot's state", () => {
  const s = 40;
  const ops = frame(layout, snapshot, 0, ["human", "agent"], s);
  const tiles = ops.filter((o) => o.op === "rect" && o.w === s && o.h === s);
  assert.equal(tiles.length, 20);
  const texts = ops.filter((o) => o.op === "text").map((o) => o.text);
  assert.deepEqual(texts.sort(), ["15", "AI", "SERVE", "you"]);
  const onions = ops.filter((o) => o.op === "circle" && o.fill === PALETTE.onion);
  assert.equal(onions.length, 3 + 3 + 3 + 1, "three in each onion box, three in the pot, one held");
  const dishes = ops.filter((o) => o.op === "circle" && o.fill === PALETTE.dish && o.stroke === PALETTE.dishEdge);
  assert.equal(dishes.length, 1, "the dish on the counter");
  const ring = ops.find((o) => o.op === "circle" && o.fill === "#000000");
  assert.deepEqual([ring.x, ring.y], [60, 100], "my chef (seat 0 at [1, 2]) has the black ring");
  assert.equal(ops.filter((o) => o.op === "circle" && o.fill === "#000000").length, 1, "only mine");
});

test("a pot shows empty slots, onions in it, the steps left and a tick when ready", () => {
  const s = 50;
  const pot = (fields) => frame(layout, { ...snapshot, players: [], counter_objects: [], pots: [{ pos: [2, 0], ...fields }] }, 0, [], s);
  const inPot = (ops) => ops.filter((o) => o.x >= 100 && o.x <= 150 && o.y <= 50);
  const slots = (ops) => inPot(ops).filter((o) => o.op === "circle" && o.dash).length;
  const potOnions = (ops) => inPot(ops).filter((o) => o.op === "circle" && o.fill === PALETTE.onion).length;
  const empty = pot({ status: "empty", num_onions: 0, cook_time_remaining: null });
  assert.deepEqual([slots(empty), potOnions(empty)], [3, 0]);
  const two = pot({ status: "idle", num_onions: 2, cook_time_remaining: null });
  assert.deepEqual([slots(two), potOnions(two)], [1, 2]);
  const cooking = pot({ status: "cooking", num_onions: 3, cook_time_remaining: 7 });
  assert.ok(inPot(cooking).some((o) => o.op === "text" && o.text === "7"));
  const ready = pot({ status: "ready", num_onions: 3, cook_time_remaining: 0 });
  assert.ok(inPot(ready).some((o) => o.op === "circle" && o.fill === PALETTE.ready));
  assert.ok(!inPot(ready).some((o) => o.op === "text"));
});

test("labels stay inside their own cell, clear of each other and of held items, at every tile size", () => {
  const crowded = {
    ...snapshot,
    players: [{ pos: [1, 1], orient: 2, held: { name: "soup" } }, { pos: [2, 1], orient: 3, held: { name: "dish" } },
      { pos: [2, 2], orient: 0, held: { name: "onion" } }],
  };
  for (const s of [32, 40, 64, 96]) {
    const ops = frame(layout, crowded, 2, ["human", "agent", "human"], s);
    const labels = ops.filter((o) => o.op === "text" && o.role === "chef");
    assert.deepEqual(labels.map((o) => o.text), ["P1", "AI", "you"]);
    labels.forEach((o, i) => {
      const box = textBox(o);
      assert.ok(inCell(box, crowded.players[i].pos, s), `label ${o.text} inside its cell at size ${s}`);
      labels.slice(i + 1).forEach((other) => assert.ok(!overlaps(box, textBox(other)), `${o.text} / ${other.text} at ${s}`));
    });
    // held items sit in front of the chef, beside the label
    const held = ops.filter((o) => o.op === "circle" && (o.fill === PALETTE.dish || o.fill === PALETTE.soup || o.fill === PALETTE.onion) &&
      labels.some((l) => Math.hypot(o.x - l.x, o.y - l.y) < s / 2));
    for (const item of held) {
      for (const label of labels) {
        const box = textBox(label);
        const nx = Math.max(box.x0, Math.min(item.x, box.x1)), ny = Math.max(box.y0, Math.min(item.y, box.y1));
        assert.ok(Math.hypot(item.x - nx, item.y - ny) >= item.r - 0.5, `an item covers label ${label.text} at ${s}`);
      }
    }
  }
});

test("tiles fit the box they are given, within readable limits", () => {
  const grid = ["XXXXXXXXX", "X       X", "X       X", "X       X", "X       X", "X       X", "XXXXXXXXX"]; // 9 x 7
  assert.equal(fitTile(grid, 900, 420), 60);
  assert.equal(fitTile(grid, 450, 1000), 50);
  assert.equal(fitTile(grid, 2000, 2000), 96, "no larger than max");
  assert.equal(fitTile(grid, 100, 100), 32, "no smaller than min");
});

test("every legend icon draws inside its square", () => {
  for (const kind of ["onion", "dish", "soup", "onionBox", "dishRack", "pot", "cooking", "ready", "serving", "counter", "chef"]) {
    const ops = legendOps(kind, 30, { colour: PALETTE.agent, label: "AI" });
    assert.ok(ops.length >= 1, kind);
    for (const o of ops.filter((op) => op.op === "circle")) {
      assert.ok(o.x - o.r >= -3 && o.x + o.r <= 33 && o.y - o.r >= -3 && o.y + o.r <= 33, `${kind} circle inside`);
    }
  }
});

test("a chef's colour says its role, the same at any seat and in either condition", () => {
  const solo = chefColours(0, ["human", "agent"]);
  const pairSeat1 = chefColours(1, ["human", "human", "agent"]);
  const pairSeat0 = chefColours(0, ["human", "human", "agent"]);
  assert.deepEqual([solo[0], pairSeat1[1], pairSeat0[0]], [PALETTE.me, PALETTE.me, PALETTE.me], "you: one colour");
  assert.deepEqual([solo[1], pairSeat1[2], pairSeat0[2]], [PALETTE.agent, PALETTE.agent, PALETTE.agent], "the AI: one colour");
  assert.equal(pairSeat1[0], pairSeat0[1], "the teammate: one colour");
  const fills = new Set(pairSeat0.map((c) => c.fill));
  assert.equal(fills.size, 3, "you, the teammate and the AI differ");
  const watched = chefColours(-1, ["human", "human", "agent"]);
  assert.equal(new Set(watched.map((c) => c.fill)).size, 3, "a spectator tells all three apart");
  const chefs = frame({ grid: ["XXXXX", "X   X", "XXXXX"] }, { pots: [], counter_objects: [],
    players: [{ pos: [1, 1], orient: 0, held: null }, { pos: [2, 1], orient: 0, held: null }, { pos: [3, 1], orient: 0, held: null }] },
  1, ["human", "human", "agent"], 40).filter((op) => op.op === "circle" && op.fill !== "#000000").map((op) => op.fill);
  assert.deepEqual(chefs, [PALETTE.people[0].fill, PALETTE.me.fill, PALETTE.agent.fill]);
});

test("keys map to the reference action order", () => {
  assert.equal(actionForKey("ArrowUp"), ACTIONS.NORTH);
  assert.equal(actionForKey("ArrowLeft"), 3);
  assert.equal(actionForKey(" "), 5);
  assert.equal(actionForKey("X"), ACTIONS.STAY);
  assert.equal(actionForKey("q"), null);
});

test("server frames parse and unknown types are flagged", () => {
  assert.equal(parseServer('{"type":"ack","t":3}').t, 3);
  assert.equal(parseServer('{"type":"boom"}').type, "unknown");
  assert.ok(MESSAGE_TYPES.includes("game_over"));
});
