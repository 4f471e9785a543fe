// Draws a frame from a snapshot and nothing else. `frame()` is pure (tested with node --test): it turns a
// snapshot into a list of drawing operations; `paint()` replays them on a canvas.

// Colour-blind-safe palette (Okabe-Ito).
export const PALETTE = {
  floor: "#f4efe6", counter: "#b8a78c", pot: "#3d3d3d", onionPile: "#e69f00", dishPile: "#f0f0f0",
  serving: "#009e73", onion: "#e69f00", dish: "#ffffff", soup: "#d55e00", text: "#1b1b1b",
  seats: ["#0072b2", "#cc79a7", "#56b4e9", "#f0e442"],
};
const TILE = { X: "counter", P: "pot", O: "onionPile", D: "dishPile", S: "serving" };
const ARROW = [[0, -1], [0, 1], [1, 0], [-1, 0]];

/**
 * @param {{grid: string[]}} layout  @param {object} snapshot  @param {number} mySeat  @param {string[]} seatKinds
 * @param {number} size pixels per cell
 * @returns {Array<object>} drawing operations: {op: "rect"|"circle"|"text"|"line", ...}
 */
export function frame(layout, snapshot, mySeat, seatKinds, size = 64) {
  const ops = [];
  layout.grid.forEach((row, y) => [...row].forEach((ch, x) => {
    const kind = TILE[ch] ?? "floor";
    ops.push({ op: "rect", x: x * size, y: y * size, w: size, h: size, fill: PALETTE[kind], stroke: "#8a7b64" });
    const label = { serving: "serve", onionPile: "onions", dishPile: "dishes", pot: "pot" }[kind];
    const colour = kind === "pot" ? "#ffffff" : PALETTE.text;
    if (label) ops.push({ op: "text", x: x * size + size / 2, y: y * size + size * 0.82, text: label, size: Math.max(11, size / 5), fill: colour }); // readable in small kitchens
  }));
  for (const pot of snapshot.pots) {
    const [x, y] = pot.pos;
    const cx = x * size + size / 2, cy = y * size + size / 2;
    for (let i = 0; i < pot.num_onions; i++) {
      ops.push({ op: "circle", x: cx + (i - 1) * size / 4, y: cy - size / 8, r: size / 10, fill: PALETTE.onion });
    }
    if (pot.status === "cooking") ops.push({ op: "text", x: cx, y: cy + size / 4, text: String(pot.cook_time_remaining), size: size / 4, fill: "#ffffff" });
    if (pot.status === "ready") ops.push({ op: "text", x: cx, y: cy + size / 4, text: "ready", size: size / 5, fill: "#ffffff" });
  }
  for (const obj of snapshot.counter_objects) ops.push(item(obj.name, obj.pos, size));
  snapshot.players.forEach((player, seat) => {
    const [x, y] = player.pos;
    const cx = x * size + size / 2, cy = y * size + size / 2;
    const [dx, dy] = ARROW[player.orient];
    ops.push({ op: "circle", x: cx, y: cy, r: size * 0.34, fill: PALETTE.seats[seat % 4], stroke: seat === mySeat ? "#000000" : null, lineWidth: seat === mySeat ? 4 : 1 });
    ops.push({ op: "line", x1: cx, y1: cy, x2: cx + dx * size * 0.45, y2: cy + dy * size * 0.45, stroke: "#000000", lineWidth: 3 });
    const label = seat === mySeat ? "you" : (seatKinds[seat] === "agent" ? "AI" : `P${seat + 1}`);
    ops.push({ op: "text", x: cx, y: cy - size * 0.42, text: label, size: Math.max(11, size / 4.5) });
    if (player.held) ops.push(item(player.held.name, player.pos, size, 0.5));
  });
  return ops;
}

function item(name, [x, y], size, scale = 1) {
  const fill = PALETTE[name] ?? "#999999";
  return { op: "circle", x: x * size + size / 2, y: y * size + size / 2 + size * 0.12 * (scale < 1 ? 1 : 0), r: size * 0.16 * (name === "onion" ? 0.8 : 1) * (scale < 1 ? 0.9 : 1), fill, stroke: "#333333" };
}

/** Replay drawing operations on a 2D context. */
export function paint(ctx, ops) {
  for (const o of ops) {
    ctx.lineWidth = o.lineWidth ?? 1;
    if (o.op === "rect") {
      ctx.fillStyle = o.fill; ctx.fillRect(o.x, o.y, o.w, o.h);
      if (o.stroke) { ctx.strokeStyle = o.stroke; ctx.strokeRect(o.x, o.y, o.w, o.h); }
    } else if (o.op === "circle") {
      ctx.beginPath(); ctx.arc(o.x, o.y, o.r, 0, 2 * Math.PI); ctx.fillStyle = o.fill; ctx.fill();
      if (o.stroke) { ctx.strokeStyle = o.stroke; ctx.stroke(); }
    } else if (o.op === "line") {
      ctx.beginPath(); ctx.moveTo(o.x1, o.y1); ctx.lineTo(o.x2, o.y2); ctx.strokeStyle = o.stroke; ctx.stroke();
    } else if (o.op === "text") {
      ctx.fillStyle = o.fill ?? PALETTE.text; ctx.font = `${Math.round(o.size)}px sans-serif`;
      ctx.textAlign = "center"; ctx.textBaseline = "middle"; ctx.fillText(o.text, o.x, o.y);
    }
  }
}
