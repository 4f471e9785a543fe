// Draws a frame from a snapshot and nothing else. `frame()` is pure (tested with node --test): it turns a
// snapshot into a list of drawing operations; `paint()` replays them on a canvas. Every icon is geometry in
// units of one cell, so the kitchen scales to any tile size (`fitTile`) and the legend reuses the same icons.
import { chefLabel } from "./texts.js";

// Colour-blind-safe palette (Okabe-Ito) for everything that carries meaning.
export const PALETTE = {
  floor: "#f6f1e7", floorLine: "#e4dccd", counter: "#c9ad80", counterEdge: "#8d6f45", text: "#1b1b1b",
  pot: "#333333", potRim: "#5b5b5b", slot: "#eadfc9", serving: "#009e73", crate: "#8b5a2b",
  onion: "#e69f00", onionEdge: "#8f6200", sprout: "#2f7d32", dish: "#ffffff", dishEdge: "#6f6f6f", soup: "#d55e00",
  ready: "#009e73", timer: "#ffffff",
  // chefs by role, the same in every game and condition: you, the other people (in seat order), the AI partners
  me: { fill: "#0072b2", text: "#ffffff" },
  people: [{ fill: "#cc79a7", text: "#000000" }, { fill: "#56b4e9", text: "#000000" }, { fill: "#ffffff", text: "#000000" }],
  agent: { fill: "#f0e442", text: "#000000" },
};

/**
 * Each seat's chef colour, by role: the participant's own always blue, AI partners always yellow, other people pink
 * then sky blue. A spectator (mySeat -1) sees the people in the colours a participant would, first seat first.
 * @param {number} mySeat  @param {string[]} seatKinds
 * @returns {Array<{fill: string, text: string}>}
 */
export function chefColours(mySeat, seatKinds) {
  const people = seatKinds.map((kind, seat) => seat).filter((seat) => seatKinds[seat] !== "agent" && seat !== mySeat);
  const first = mySeat >= 0 ? [] : [PALETTE.me];
  const others = [...first, ...PALETTE.people];
  return seatKinds.map((kind, seat) => seat === mySeat ? PALETTE.me : kind === "agent" ? PALETTE.agent :
    others[people.indexOf(seat)] ?? PALETTE.people.at(-1));
}
const DIRECTIONS = [[0, -1], [0, 1], [1, 0], [-1, 0]]; // orient: NORTH, SOUTH, EAST, WEST

/**
 * The tile size that fits a grid in a box: as large as the box allows, between `min` and `max` [px].
 * @param {string[]} grid  @param {number} maxW  @param {number} maxH
 */
export function fitTile(grid, maxW, maxH, min = 32, max = 96) {
  const size = Math.floor(Math.min(maxW / grid[0].length, maxH / grid.length));
  return Math.max(min, Math.min(max, size));
}

/** Smallest readable text for a tile of `s` pixels [px]. */
const font = (s, share) => Math.max(10, Math.round(s * share));

export function onionIcon(cx, cy, r) {
  return [
    { op: "line", x1: cx, y1: cy - r * 0.7, x2: cx - r * 0.45, y2: cy - r * 1.35, stroke: PALETTE.sprout, lineWidth: Math.max(1.5, r * 0.28) },
    { op: "line", x1: cx, y1: cy - r * 0.7, x2: cx + r * 0.4, y2: cy - r * 1.3, stroke: PALETTE.sprout, lineWidth: Math.max(1.5, r * 0.28) },
    { op: "circle", x: cx, y: cy, r, fill: PALETTE.onion, stroke: PALETTE.onionEdge, lineWidth: Math.max(1, r * 0.14) },
    { op: "line", x1: cx, y1: cy - r * 0.75, x2: cx, y2: cy + r * 0.75, stroke: PALETTE.onionEdge, lineWidth: Math.max(1, r * 0.1) },
  ];
}

export function dishIcon(cx, cy, r, withSoup = false) {
  const ops = [
    { op: "circle", x: cx, y: cy, r, fill: PALETTE.dish, stroke: PALETTE.dishEdge, lineWidth: Math.max(1, r * 0.1) },
    { op: "circle", x: cx, y: cy, r: r * 0.64, fill: withSoup ? PALETTE.soup : PALETTE.dish, stroke: withSoup ? "#8a3c00" : "#c4c4c4",
      lineWidth: Math.max(1, r * 0.08) },
  ];
  if (withSoup) {
    for (const [dx, dy] of [[-0.25, -0.15], [0.22, -0.2], [0, 0.25]]) {
      ops.push({ op: "circle", x: cx + dx * r, y: cy + dy * r, r: r * 0.12, fill: PALETTE.onion });
    }
  }
  return ops;
}

/** An object (onion, dish, soup) centred at (cx, cy), `s` the tile size, `scale` 1 on a counter. */
export function itemIcon(name, cx, cy, s, scale = 1) {
  if (name === "onion") return onionIcon(cx, cy, s * 0.16 * scale);
  if (name === "dish") return dishIcon(cx, cy, s * 0.21 * scale);
  if (name === "soup") return dishIcon(cx, cy, s * 0.22 * scale, true);
  return [{ op: "circle", x: cx, y: cy, r: s * 0.15 * scale, fill: "#999999", stroke: "#333333" }];
}

function tileOps(kind, x0, y0, s) {
  const cx = x0 + s / 2, cy = y0 + s / 2;
  if (kind === " ") return [{ op: "rect", x: x0, y: y0, w: s, h: s, fill: PALETTE.floor, stroke: PALETTE.floorLine }];
  const ops = [{ op: "rect", x: x0, y: y0, w: s, h: s, fill: PALETTE.counter, stroke: PALETTE.counterEdge }];
  if (kind === "O") { // onion box: a crate of onions
    ops.push({ op: "rect", x: x0 + s * 0.12, y: y0 + s * 0.42, w: s * 0.76, h: s * 0.46, r: s * 0.06, fill: PALETTE.crate, stroke: "#5a3a1a" });
    for (const [dx, dy] of [[-0.18, -0.02], [0.18, -0.02], [0, 0.1]]) ops.push(...onionIcon(cx + dx * s, y0 + s * (0.42 + dy), s * 0.13));
  } else if (kind === "D") { // dish rack: a stack of plates
    for (const dy of [0.14, 0.02, -0.1]) {
      ops.push({ op: "ellipse", x: cx, y: cy + dy * s, rx: s * 0.32, ry: s * 0.12, fill: PALETTE.dish, stroke: PALETTE.dishEdge, lineWidth: Math.max(1, s * 0.02) });
    }
  } else if (kind === "S") { // serving window
    ops.push({ op: "rect", x: x0 + s * 0.06, y: y0 + s * 0.06, w: s * 0.88, h: s * 0.88, r: s * 0.08, fill: PALETTE.serving, stroke: "#ffffff", lineWidth: Math.max(1.5, s * 0.04) });
    ops.push({ op: "poly", points: [[cx - s * 0.14, cy - s * 0.12], [cx, cy - s * 0.3], [cx + s * 0.14, cy - s * 0.12]], stroke: "#ffffff", lineWidth: Math.max(2, s * 0.05) });
    if (s >= 40) ops.push({ op: "text", x: cx, y: cy + s * 0.14, text: "SERVE", size: font(s, 0.17), fill: "#ffffff", weight: "bold" });
  } else if (kind === "P") { // pot: drawn empty here, its onions and timer come from the snapshot
    ops.push({ op: "rect", x: x0 + s * 0.04, y: y0 + s * 0.5, w: s * 0.92, h: s * 0.08, r: s * 0.03, fill: PALETTE.pot });
    ops.push({ op: "rect", x: x0 + s * 0.14, y: y0 + s * 0.36, w: s * 0.72, h: s * 0.54, r: s * 0.12, fill: PALETTE.pot, stroke: "#111111" });
    ops.push({ op: "rect", x: x0 + s * 0.1, y: y0 + s * 0.33, w: s * 0.8, h: s * 0.08, r: s * 0.03, fill: PALETTE.potRim });
  }
  return ops;
}

/** What a pot shows: one slot per onion (filled as they go in), the steps left while cooking, a tick when ready. */
export function potOps(pot, x0, y0, s) {
  const ops = [];
  const cx = x0 + s / 2;
  for (let i = 0; i < 3; i++) {
    const x = cx + (i - 1) * s * 0.25, y = y0 + s * 0.17;
    if (i < pot.num_onions) ops.push(...onionIcon(x, y + s * 0.02, s * 0.095));
    else ops.push({ op: "circle", x, y: y + s * 0.02, r: s * 0.085, fill: PALETTE.slot, stroke: PALETTE.onionEdge, lineWidth: 1, dash: [2, 2] });
  }
  const by = y0 + s * 0.66; // the pot body's centre
  if (pot.status === "cooking") {
    ops.push({ op: "text", x: cx, y: by, text: String(pot.cook_time_remaining), size: font(s, 0.28), fill: PALETTE.timer, weight: "bold" });
  } else if (pot.status === "ready") {
    const r = s * 0.17;
    ops.push({ op: "circle", x: cx, y: by, r, fill: PALETTE.ready, stroke: "#ffffff", lineWidth: Math.max(1, s * 0.03) });
    ops.push({ op: "poly", points: [[cx - r * 0.5, by], [cx - r * 0.1, by + r * 0.4], [cx + r * 0.55, by - r * 0.4]], stroke: "#ffffff", lineWidth: Math.max(2, s * 0.05) });
  }
  return ops;
}

/** One chef: its role's colour, a black ring for the participant's own, a label inside, what it holds in front. */
export function chefOps(player, colour, label, isMine, s) {
  const [x, y] = player.pos;
  const cx = x * s + s / 2, cy = y * s + s / 2;
  const [dx, dy] = DIRECTIONS[player.orient];
  const r = s * 0.33;
  const ops = [];
  if (isMine) ops.push({ op: "circle", x: cx, y: cy, r: r + Math.max(2, s * 0.05), fill: "#000000" });
  ops.push({ op: "circle", x: cx, y: cy, r, fill: colour.fill, stroke: "#222222", lineWidth: Math.max(1, s * 0.025) });
  if (!player.held) { // the nose shows where the chef faces; a held item shows it otherwise
    const px = -dy, py = dx;
    ops.push({ op: "poly", closed: true, fill: "#222222", points: [[cx + dx * s * 0.47, cy + dy * s * 0.47],
      [cx + dx * r * 0.95 + px * s * 0.11, cy + dy * r * 0.95 + py * s * 0.11], [cx + dx * r * 0.95 - px * s * 0.11, cy + dy * r * 0.95 - py * s * 0.11]] });
  }
  // the label at the centre, a held item at the rim: apart at any tile size from 32 px (render.test.js)
  ops.push({ op: "text", x: cx, y: cy, text: label, size: Math.max(8, s * 0.19), fill: colour.text, weight: "bold", role: "chef" });
  if (player.held) ops.push(...itemIcon(player.held.name, cx + dx * s * 0.37, cy + dy * s * 0.37, s, 0.6));
  return ops;
}

/**
 * @param {{grid: string[]}} layout  @param {object} snapshot  @param {number} mySeat  @param {string[]} seatKinds
 * @param {number} size pixels per cell
 * @returns {Array<object>} drawing operations: {op: "rect"|"circle"|"ellipse"|"poly"|"text"|"line", ...}
 */
export function frame(layout, snapshot, mySeat, seatKinds, size = 64) {
  const s = size;
  const ops = [];
  layout.grid.forEach((row, y) => [...row].forEach((ch, x) => ops.push(...tileOps("XPODS".includes(ch) ? ch : " ", x * s, y * s, s))));
  for (const pot of snapshot.pots) ops.push(...potOps(pot, pot.pos[0] * s, pot.pos[1] * s, s));
  for (const obj of snapshot.counter_objects) ops.push(...itemIcon(obj.name, obj.pos[0] * s + s / 2, obj.pos[1] * s + s / 2, s));
  const colours = chefColours(mySeat, seatKinds.length ? seatKinds : snapshot.players.map(() => "human"));
  snapshot.players.forEach((player, seat) => ops.push(...chefOps(player, colours[seat] ?? PALETTE.people.at(-1),
    chefLabel(seat, mySeat, seatKinds), seat === mySeat, s)));
  return ops;
}

/**
 * The drawing of one legend entry in a `size`-pixel square: a tile, an item or a chef.
 * @param {"onion"|"dish"|"soup"|"onionBox"|"dishRack"|"pot"|"cooking"|"ready"|"serving"|"counter"|"chef"} kind
 * @param {{colour?: {fill: string, text: string}, label?: string, isMine?: boolean}} chef for kind "chef"
 */
export function legendOps(kind, size, chef = {}) {
  const s = size, c = s / 2;
  const tile = { onionBox: "O", dishRack: "D", serving: "S", counter: "X", pot: "P", cooking: "P", ready: "P" }[kind];
  if (tile) {
    const ops = tileOps(tile, 0, 0, s);
    if (kind === "pot") ops.push(...potOps({ num_onions: 2, status: "idle" }, 0, 0, s));
    if (kind === "cooking") ops.push(...potOps({ num_onions: 3, status: "cooking", cook_time_remaining: 12 }, 0, 0, s));
    if (kind === "ready") ops.push(...potOps({ num_onions: 3, status: "ready" }, 0, 0, s));
    return ops;
  }
  if (kind === "chef") {
    return [...tileOps(" ", 0, 0, s), ...chefOps({ pos: [0, 0], orient: 2, held: null }, chef.colour ?? PALETTE.me, chef.label ?? "", !!chef.isMine, s)];
  }
  return [...tileOps(" ", 0, 0, s), ...itemIcon(kind, c, c, s, 1.3)];
}

/** Replay drawing operations on a 2D context. */
export function paint(ctx, ops) {
  for (const o of ops) {
    ctx.lineWidth = o.lineWidth ?? 1;
    ctx.setLineDash?.(o.dash ?? []);
    ctx.beginPath();
    if (o.op === "rect") {
      if (o.r && ctx.roundRect) ctx.roundRect(o.x, o.y, o.w, o.h, o.r); else ctx.rect(o.x, o.y, o.w, o.h);
    } else if (o.op === "circle") {
      ctx.arc(o.x, o.y, o.r, 0, 2 * Math.PI);
    } else if (o.op === "ellipse") {
      ctx.ellipse(o.x, o.y, o.rx, o.ry, 0, 0, 2 * Math.PI);
    } else if (o.op === "poly") {
      o.points.forEach(([x, y], i) => (i ? ctx.lineTo(x, y) : ctx.moveTo(x, y)));
      if (o.closed) ctx.closePath();
    } else if (o.op === "line") {
      ctx.moveTo(o.x1, o.y1); ctx.lineTo(o.x2, o.y2);
    } else if (o.op === "text") {
      ctx.fillStyle = o.fill ?? PALETTE.text;
      ctx.font = `${o.weight ?? "normal"} ${Math.round(o.size)}px system-ui, sans-serif`;
      ctx.textAlign = "center"; ctx.textBaseline = "middle";
      ctx.fillText(o.text, o.x, o.y);
      continue;
    }
    if (o.fill && o.op !== "line") { ctx.fillStyle = o.fill; ctx.fill(); }
    if (o.stroke) { ctx.strokeStyle = o.stroke; ctx.lineCap = "round"; ctx.lineJoin = "round"; ctx.stroke(); }
  }
  ctx.setLineDash?.([]);
}
