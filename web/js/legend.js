// The kitchen's legend: each icon drawn by render.js beside what it means, and the chefs' colours for this game.
// `legendEntries` is pure (node tests); `legendElement` builds the DOM list.
import { el } from "./dom.js";
import { chefColours, legendOps, paint } from "./render.js";
import { chefLabel, seatName } from "./texts.js";

/**
 * What the legend lists for a game: first the chefs (own first), then the kitchen's things in the order a soup is made.
 * Each entry is one line: its icons (render.js `legendOps` kinds) and what they mean.
 * @param {number} mySeat  @param {string[]} seatKinds
 * @returns {Array<{icons: Array<{kind: string, chef?: {colour: {fill: string, text: string}, label: string, isMine: boolean}}>, text: string}>}
 */
export function legendEntries(mySeat, seatKinds) {
  const seats = [mySeat, ...seatKinds.map((_, seat) => seat).filter((seat) => seat !== mySeat)].filter((seat) => seat >= 0);
  const colours = chefColours(mySeat, seatKinds);
  const chefs = seats.map((seat) => ({
    icons: [{ kind: "chef", chef: { colour: colours[seat], label: chefLabel(seat, mySeat, seatKinds), isMine: seat === mySeat } }],
    text: seat === mySeat ? `You (${seatName(seat)}): black ring` : `${seatKinds[seat] === "agent" ? "AI partner" : "Your teammate"} (${seatName(seat)})`,
  }));
  const icons = (...kinds) => kinds.map((kind) => ({ kind }));
  return [...chefs,
    { icons: icons("onionBox", "onion"), text: "Onion box, onion" },
    { icons: icons("pot", "cooking", "ready"), text: "Pot: onions in it (3 cook), steps left, ready" },
    { icons: icons("dishRack", "dish", "soup"), text: "Dish rack, dish, soup in a dish" },
    { icons: icons("serving"), text: "Serving window: 20 points a soup" },
    { icons: icons("counter"), text: "Counter: put things down" },
  ];
}

/** The legend as a list, icons drawn at `size` pixels. */
export function legendElement(mySeat, seatKinds, size = 30) {
  const ratio = globalThis.devicePixelRatio || 1;
  const icon = ({ kind, chef }) => {
    const canvas = el("canvas", { width: Math.round(size * ratio), height: Math.round(size * ratio), "aria-hidden": "true" });
    canvas.style.width = canvas.style.height = `${size}px`;
    const ctx = canvas.getContext("2d");
    ctx.scale(ratio, ratio);
    paint(ctx, legendOps(kind, size, chef));
    return canvas;
  };
  return el("ul", { class: "legend", "aria-label": "What the pictures mean" }, ...legendEntries(mySeat, seatKinds).map((entry) =>
    el("li", {}, el("span", { class: "icons" }, ...entry.icons.map(icon)), el("span", { text: entry.text }))));
}
