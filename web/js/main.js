// play.html: one game by seat token (the practice games of the home page). No globals.
import { startGame } from "./game.js";

const token = new URLSearchParams(location.search).get("token");
const byId = (id) => document.getElementById(id);
if (!token) {
  byId("status").textContent = "No seat token in the link. Start a game from the home page.";
} else {
  startGame({ canvas: byId("kitchen"), status: byId("status"), step: byId("step"), score: byId("score"),
    notice: byId("notice"), who: byId("who") }, token);
}
