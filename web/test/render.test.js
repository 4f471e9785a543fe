import { test } from "node:test";
import assert from "node:assert/strict";
import { frame } from "../js/render.js";
import { actionForKey, ACTIONS } from "../js/input.js";
import { parseServer, MESSAGE_TYPES } from "../js/net.js";

const layout = { grid: ["XXPXX", "O  2O", "X1  X", "XDXSX"] };
const snapshot = {
  timestep: 3,
  players: [{ pos: [1, 2], orient: 0, held: { name: "onion" } }, { pos: [3, 1], orient: 2, held: null }],
  counter_objects: [{ pos: [0, 2], name: "dish" }],
  pots: [{ pos: [2, 0], status: "cooking", num_onions: 3, num_tomatoes: 0, cooking_tick: 5, cook_time_remaining: 15, is_ready: false }],
};

test("frame draws every tile, agent, held item, counter item and pot state", () => {
  const ops = frame(layout, snapshot, 0, ["human", "agent"], 10);
  assert.equal(ops.filter((o) => o.op === "rect").length, 20);
  const labels = ops.filter((o) => o.op === "text").map((o) => o.text);
  assert.ok(labels.includes("you") && labels.includes("AI") && labels.includes("15"));
  const onions = ops.filter((o) => o.op === "circle" && o.fill === "#e69f00");
  assert.equal(onions.length, 4); // three in the pot, one held
  const me = ops.find((o) => o.op === "circle" && o.lineWidth === 4);
  assert.deepEqual([me.x, me.y], [15, 25]);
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
