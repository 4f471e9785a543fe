// What the game pages say, in one place: counts with the right plural, the score line, the names participants
// know the seats by (P1, P2, ...), and the messages for a link that cannot work. Pure (tested with node --test).

/** "1 soup", "2 soups", "0 soups". */
export function count(n, one, many = `${one}s`) {
  return `${n} ${n === 1 ? one : many}`;
}

/**
 * The status bar's score: the points shown to participants (20 per soup delivered) and the soups behind them.
 * @param {number} score  @param {number | undefined} deliveries
 */
export function scoreText(score, deliveries) {
  return deliveries === undefined || deliveries === null ? `Score ${score}` : `Score ${score} · ${count(deliveries, "soup")}`;
}

/** A finished game's result: "final score 40 · 2 soups delivered" (the soups left out when unknown). */
export function finalText(score, deliveries) {
  const soups = deliveries === undefined || deliveries === null ? "" : ` · ${count(deliveries, "soup")} delivered`;
  return `final score ${score}${soups}`;
}

/** The status line at the end of a game: the same numbers as the score in the final state. */
export function gameOverText(score, deliveries) {
  return `Game over: ${finalText(score, deliveries)}`;
}

/** How participants know a seat: "P1", "P2", ... */
export function seatName(seat) {
  return `P${seat + 1}`;
}

/** A seat as the other chefs see it: "you", "the AI" or "teammate P2". */
export function seatRole(seat, mySeat, seatKinds) {
  if (seat === mySeat) return "you";
  return seatKinds[seat] === "agent" ? "the AI" : `teammate ${seatName(seat)}`;
}

/** The short label drawn on a chef: "you", "AI" or "P2". */
export function chefLabel(seat, mySeat, seatKinds) {
  if (seat === mySeat) return "you";
  return seatKinds[seat] === "agent" ? "AI" : seatName(seat);
}

const FATAL = {
  bad_token: "This game link is not valid. Check that you opened the whole link you were given, or start a new game from the home page.",
  bad_hello: "This game link is not valid. Check that you opened the whole link you were given, or start a new game from the home page.",
  bad_version: "This page is out of date: the server was updated. Reload the page to go on.",
  not_joined: "The game could not be joined. Reload the page to try again.",
};

/** What to tell a participant when the server refuses the seat for good (see net.js `TERMINAL_ERRORS`). */
export function fatalText(code) {
  return FATAL[code] ?? "The game cannot be joined. Reload the page to try again.";
}
