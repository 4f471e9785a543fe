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
