// The only module that touches WebSocket. Message shapes mirror server/messages.py (one source of truth;
// tests/server/test_web_protocol.py checks these typedef names against the pydantic models).

/** @typedef {{type: "hello", seat_token: string, protocol_version: number}} HelloMsg */
/** @typedef {{type: "action", t: number, action: number}} ActionMsg */
/** @typedef {{type: "ping"}} PingMsg */
/** @typedef {{type: "welcome", game_id: number, seat: number, n_seats: number, layout: {name: string, grid: string[]}, horizon: number, seat_kinds: string[], heartbeat_s: number}} WelcomeMsg */
/** @typedef {{type: "state", t: number, snapshot: object, score: number, deliveries: number, waiting_for: number[]}} StateMsg */
/** @typedef {{type: "ack", t: number}} AckMsg */
/** @typedef {{type: "game_over", score: number, deliveries: number}} GameOverMsg */
/** @typedef {{type: "paused", reason: string, waiting_for: number[]}} PausedMsg */
/** @typedef {{type: "resumed"}} ResumedMsg */
/** @typedef {{type: "superseded"}} SupersededMsg */
/** @typedef {{type: "pong"}} PongMsg */
/** @typedef {{type: "error", code: string, message: string}} ErrorMsg */

export const PROTOCOL_VERSION = 1;
export const MESSAGE_TYPES = ["welcome", "state", "ack", "game_over", "paused", "resumed", "superseded", "pong", "error"];
/** Error codes after which the server closes the socket and a retry cannot help: the loop stops. */
export const TERMINAL_ERRORS = ["bad_token", "bad_hello", "bad_version", "not_joined"];
/** The ping period used until `welcome` names the server's [s]. */
export const DEFAULT_HEARTBEAT_S = 5;
/** A socket that delivered nothing for this many heartbeats is taken as dead (the server uses the same rule). */
export const SILENT_BEATS = 3;

/** Parse a server frame; unknown types are reported, not thrown. */
export function parseServer(text) {
  const msg = JSON.parse(text);
  if (!MESSAGE_TYPES.includes(msg.type)) return { type: "unknown", raw: msg };
  return msg;
}

/** The wait before reconnect attempt `attempt` (0, 1, ...): 0.5 s doubling up to 8 s [ms]. */
export function retryDelay(attempt) {
  return Math.min(500 * 2 ** attempt, 8000);
}

/**
 * Connect with automatic reconnect (same seat token), calling handlers[msg.type](msg).
 *
 * - handlers.connection(isConnected) reports the link for the "disconnected" notice: true once `welcome` arrives.
 * - A ping goes out every `welcome.heartbeat_s`; a socket that delivered nothing (not even `pong`) for
 *   SILENT_BEATS heartbeats is closed and replaced, with the same backoff as any other reconnect, because a
 *   network cut without a close frame never fires `close` in time.
 * - An error in TERMINAL_ERRORS, or `superseded`, ends the loop: handlers.fatal(msg) gets the error.
 * @param {{WebSocket?: Function, setTimeout?: Function, clearTimeout?: Function}} env what to use instead of the
 *   browser's (node tests pass fakes)
 */
export function connect(url, seatToken, handlers, env = {}) {
  const Socket = env.WebSocket ?? globalThis.WebSocket;
  const later = env.setTimeout ?? globalThis.setTimeout.bind(globalThis);
  const cancel = env.clearTimeout ?? globalThis.clearTimeout.bind(globalThis);
  let socket = null;
  let isStopped = false;
  let attempt = 0;
  let heartbeatS = DEFAULT_HEARTBEAT_S;
  const timers = { ping: null, silence: null, retry: null };
  const clear = (name) => { if (timers[name] !== null) cancel(timers[name]); timers[name] = null; };
  const send = (msg) => { if (socket?.readyState === 1) socket.send(JSON.stringify(msg)); };

  const ping = () => {
    send({ type: "ping" });
    timers.ping = later(ping, heartbeatS * 1000);
  };
  const heard = () => { // anything from the server proves the link is alive
    clear("silence");
    const dead = socket;
    timers.silence = later(() => { if (socket === dead) drop(); }, SILENT_BEATS * heartbeatS * 1000);
  };
  const drop = () => { // forget the current socket and (unless stopped) open another after the backoff
    const old = socket;
    socket = null;
    clear("ping"); clear("silence");
    if (old) {
      try { old.close(); } catch { /* already closing */ }
      if (!isStopped) handlers.connection?.(false);
    }
    if (!isStopped && timers.retry === null) {
      timers.retry = later(() => { timers.retry = null; open(); }, retryDelay(attempt));
      attempt += 1;
    }
  };
  const open = () => {
    const ws = new Socket(url);
    socket = ws;
    heard(); // a socket that never opens is dropped the same way
    ws.addEventListener("open", () => {
      if (ws !== socket) return;
      ws.send(JSON.stringify({ type: "hello", seat_token: seatToken, protocol_version: PROTOCOL_VERSION }));
      clear("ping");
      timers.ping = later(ping, heartbeatS * 1000);
    });
    ws.addEventListener("message", (event) => {
      if (ws !== socket) return; // a replaced socket's late frames
      heard();
      const msg = parseServer(event.data);
      if (msg.type === "welcome") {
        attempt = 0;
        if (msg.heartbeat_s > 0) heartbeatS = msg.heartbeat_s;
        heard();
        clear("ping");
        timers.ping = later(ping, heartbeatS * 1000);
        handlers.connection?.(true);
      }
      if (msg.type === "superseded") isStopped = true;
      if (msg.type === "error" && TERMINAL_ERRORS.includes(msg.code)) {
        isStopped = true;
        handlers.fatal?.(msg);
        return;
      }
      const handler = handlers[msg.type];
      if (handler) handler(msg);
      else console.warn("unhandled message", msg);
    });
    ws.addEventListener("close", () => { if (ws === socket) drop(); });
  };
  open();
  return {
    sendAction: (t, action) => send({ type: "action", t, action }),
    close: () => { isStopped = true; clear("retry"); drop(); },
    /** Reconnect at once if the link is down (e.g. the tab became visible again or the network came back). */
    wake: () => { if (!isStopped && socket === null) { clear("retry"); attempt = 0; open(); } },
  };
}
