// Keyboard -> action index (0..5 in the reference order NORTH, SOUTH, EAST, WEST, STAY, INTERACT).
// Pure: main.js attaches it to the document.

export const ACTIONS = Object.freeze({ NORTH: 0, SOUTH: 1, EAST: 2, WEST: 3, STAY: 4, INTERACT: 5 });

const KEYS = {
  ArrowUp: ACTIONS.NORTH, ArrowDown: ACTIONS.SOUTH, ArrowRight: ACTIONS.EAST, ArrowLeft: ACTIONS.WEST,
  w: ACTIONS.NORTH, s: ACTIONS.SOUTH, d: ACTIONS.EAST, a: ACTIONS.WEST,
  " ": ACTIONS.INTERACT, Enter: ACTIONS.INTERACT, x: ACTIONS.STAY, ".": ACTIONS.STAY,
};

/** @param {string} key KeyboardEvent.key  @returns {number | null} the action, or null for other keys */
export function actionForKey(key) {
  const action = KEYS[key.length === 1 ? key.toLowerCase() : key];
  return action === undefined ? null : action;
}
