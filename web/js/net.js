// The only module that touches WebSocket. Message shapes mirror server/messages.py (one source of truth;
// tests/server/test_web_protocol.py checks these typedef names against the pydantic models).

/** @typedef {{type: "hello", seat_token: string, protocol_version: number}} HelloMsg */
/** @typedef {{type: "action", t: number, action: number}} ActionMsg */
/** @typedef {{type: "ping"}} PingMsg */
/** @typedef {{type: "welcome", game_id: number, seat: number, n_seats: number, layout: {name: string, grid: string[]}, horizon: number, seat_kinds: string[]}} WelcomeMsg */
/** @typedef {{type: "state", t: number, snapshot: object, score: number, waiting_for: number[]}} StateMsg */
/** @typedef {{type: "ack", t: number}} AckMsg */
/** @typedef {{type: "game_over", score: number, deliveries: number}} GameOverMsg */
/** @typedef {{type: "paused", reason: string, waiting_for: number[]}} PausedMsg */
/** @typedef {{type: "resumed"}} ResumedMsg */
/** @typedef {{type: "superseded"}} SupersededMsg */
/** @typedef {{type: "pong"}} PongMsg */
/** @typedef {{type: "error", code: string, message: string}} ErrorMsg */

export const PROTOCOL_VERSION = 1;
export const MESSAGE_TYPES = ["welcome", "state", "ack", "game_over", "paused", "resumed", "superseded", "pong", "error"];

/** Parse a server frame; unknown types are reported, not thrown. */
export function parseServer(text) {
  const msg = JSON.parse(text);
  if (!MESSAGE_TYPES.includes(msg.type)) return { type: "unknown", raw: msg };
  return msg;
}

/**
 * Connect with automatic reconnect (same seat token), calling handlers[msg.type](msg).
 * handlers.connection(isConnected) reports the socket state for the "disconnected" notice.
 */
export function connect(url, seatToken, handlers) {
  let socket = null;
  let closedByUs = false;
  let retry = 500;
  const open = () => {
    socket = new WebSocket(url);
    socket.addEventListener("open", () => {
      retry = 500;
      handlers.connection?.(true);
      socket.send(JSON.stringify({ type: "hello", seat_token: seatToken, protocol_version: PROTOCOL_VERSION }));
    });
    socket.addEventListener("message", (event) => {
      const msg = parseServer(event.data);
      if (msg.type === "superseded") closedByUs = true;
      const handler = handlers[msg.type];
      if (handler) handler(msg);
      else console.warn("unhandled message", msg);
    });
    socket.addEventListener("close", () => {
      handlers.connection?.(false);
      if (!closedByUs) setTimeout(open, retry = Math.min(retry * 2, 8000));
    });
  };
  open();
  return {
    sendAction: (t, action) => socket?.readyState === 1 && socket.send(JSON.stringify({ type: "action", t, action })),
    close: () => { closedByUs = true; socket?.close(); },
  };
}
