import { test } from "node:test";
import assert from "node:assert/strict";
import { itemControls, missingItems, phaseTitle } from "../js/questionnaire.js";

test("likert items become labelled radio groups and sliders keep their anchors", () => {
  const likert = itemControls({ scale: { kind: "likert", minimum: 1, maximum: 5, step: 1, labels: ["a", "b", "c", "d", "e"] },
    items: [{ id: "q1", text: "T", left: "", right: "" }] });
  assert.deepEqual(likert[0].options.map((o) => [o.value, o.label]), [[1, "a"], [2, "b"], [3, "c"], [4, "d"], [5, "e"]]);
  const tlx = itemControls({ scale: { kind: "slider", minimum: 0, maximum: 100, step: 5, labels: [] },
    items: [{ id: "performance", text: "P", left: "Perfect", right: "Failure" }] });
  assert.equal(tlx[0].kind, "range");
  assert.deepEqual([tlx[0].min, tlx[0].max, tlx[0].step, tlx[0].left, tlx[0].right], [0, 100, 5, "Perfect", "Failure"]);
});

test("required answers are found missing and titles never name methods", () => {
  assert.deepEqual(missingItems(["a", "b", "c"], { a: 1, c: "" }), ["b", "c"]);
  assert.equal(phaseTitle({ kind: "game", block: 1, game: 0, n_blocks: 3, n_games: 3 }), "Partner 2 of 3 · kitchen 1 of 3");
  assert.equal(phaseTitle({ kind: "waiting" }), "Waiting room");
});

test("an untouched slider answers its middle on the first key, then moves by steps within the scale", async () => {
  const { sliderKey, sliderMiddle } = await import("../js/questionnaire.js");
  const tlx = { min: 0, max: 100, step: 5 };
  assert.equal(sliderMiddle(tlx), 50);
  assert.equal(sliderMiddle({ min: 1, max: 6, step: 1 }), 4);
  assert.deepEqual(sliderKey("ArrowRight", 50, false, tlx), { value: 50 });
  assert.deepEqual(sliderKey("ArrowLeft", 50, false, tlx), { value: 50 });
  assert.deepEqual(sliderKey("Enter", 50, false, tlx), { value: 50 });
  assert.deepEqual(sliderKey(" ", 70, true, tlx), { value: 70 });
  assert.deepEqual(sliderKey("ArrowRight", 50, true, tlx), { value: 55 });
  assert.deepEqual(sliderKey("PageDown", 50, true, tlx), { value: 40 });
  assert.deepEqual(sliderKey("ArrowUp", 100, true, tlx), { value: 100 });
  assert.deepEqual(sliderKey("ArrowDown", 0, true, tlx), { value: 0 });
  assert.deepEqual(sliderKey("Home", 50, false, tlx), { value: 0 });
  assert.deepEqual(sliderKey("End", 50, true, tlx), { value: 100 });
  assert.equal(sliderKey("Tab", 50, false, tlx), null);
});

test("answers to one item go out in the order given, other items do not wait, and idle waits for all", async () => {
  // Each answer's request is held open until the test lets it finish, so the order is the queue's, not a timer's.
  const { answerQueue } = await import("../js/questionnaire.js");
  const queue = answerQueue();
  const sent = new Map(); // answer -> finish its request
  const stored = [];
  const answer = (id, value) => queue.push(id, () => new Promise((resolve) => {
    sent.set(`${id}=${value}`, () => { stored.push(`${id}=${value}`); resolve(); });
  }));
  const settle = () => new Promise((resolve) => setImmediate(resolve)); // after every pending promise step
  answer("physical", 50);
  answer("physical", 55); // waits for physical=50, however fast it would be
  answer("mental", 35); // another item: does not wait for "physical"
  queue.push("effort", () => Promise.reject(new Error("refused"))).catch(() => {});
  answer("effort", 40); // a refused answer does not stop the next one
  await settle();
  assert.deepEqual([...sent.keys()].sort(), ["effort=40", "mental=35", "physical=50"]);
  sent.get("mental=35")();
  sent.get("effort=40")();
  let idle = false;
  queue.idle().then(() => { idle = true; });
  await settle();
  assert.deepEqual(stored, ["mental=35", "effort=40"]);
  sent.get("physical=50")();
  await settle();
  assert.ok(sent.has("physical=55") && !idle, "the second answer goes out once the first is stored; idle waits");
  sent.get("physical=55")();
  await settle();
  assert.ok(idle);
  assert.deepEqual(stored, ["mental=35", "effort=40", "physical=50", "physical=55"]);
});
