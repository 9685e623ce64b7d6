// A Drape WebSocket connection: the version handshake, replies matched to commands, and (for the
// viewer) reconnection with back-off. Frames and messages are handed over as they come; nothing
// is queued here. Runs in browsers and, given the ws package's WebSocket, in Node.js.
import { SUBPROTOCOL, parseMessage, replyResult } from './protocol.js';

const INITIAL_BACKOFF_MS = 250;
const MAX_BACKOFF_MS = 8000;
const REPLY_TIMEOUT_MS = 15000;
const OPEN = 1; // WebSocket.OPEN, the same in browsers and in ws
export const CLOSE_VERSION_MISMATCH = 4001;

export class Connection {
  /**
   * @param {string} url ws://host:port/ws
   * @param {{onMessage: function(object), onFrame: function(ArrayBuffer), onStatus: function(string, string),
   *   onClose?: function({code:number, reason:string})}} handlers
   *   onStatus(state, detail): state is "connecting", "connected", "reconnecting" or "closed"
   * @param {{WebSocket?: Function, reconnect?: boolean}} options the WebSocket class (default: the
   *   browser's); reconnect (default true) retries with back-off after a close. A 4001 close (the
   *   server speaks another protocol version) is never retried.
   */
  constructor(url, handlers, { WebSocket: Socket = globalThis.WebSocket, reconnect = true } = {}) {
    this.url = url;
    this.handlers = handlers;
    this.Socket = Socket;
    this.reconnect = reconnect;
    this.nextId = 1;
    this.pending = new Map(); // id -> {resolve, reject, timer}
    this.backoff = INITIAL_BACKOFF_MS;
    this.socket = null;
    this.state = 'connecting';
    this.open();
  }

  open() {
    const socket = new this.Socket(this.url, [SUBPROTOCOL]);
    socket.binaryType = 'arraybuffer';
    this.socket = socket;
    socket.onopen = () => {
      this.backoff = INITIAL_BACKOFF_MS;
      this.setState('connected', '');
    };
    socket.onmessage = (event) => {
      if (typeof event.data !== 'string') {
        this.handlers.onFrame(event.data);
        return;
      }
      const message = parseMessage(event.data);
      if (message.type === 'reply' && message.id !== null && this.pending.has(message.id)) {
        const { resolve, reject, timer } = this.pending.get(message.id);
        clearTimeout(timer);
        this.pending.delete(message.id);
        const result = replyResult(message);
        if (result instanceof Error) reject(result);
        else resolve(result);
      }
      this.handlers.onMessage(message);
    };
    socket.onerror = () => {}; // a close follows, handled below
    socket.onclose = (event) => {
      if (this.socket !== socket) return;
      for (const { reject, timer } of this.pending.values()) {
        clearTimeout(timer);
        reject(new Error(`connection closed (${event.code})`));
      }
      this.pending.clear();
      const reason = event.reason ? `${event.code} ${event.reason}` : `code ${event.code}`;
      this.handlers.onClose?.({ code: event.code, reason: event.reason });
      if (!this.reconnect || event.code === CLOSE_VERSION_MISMATCH) {
        this.setState('closed', `closed (${reason})`);
        return;
      }
      this.setState('reconnecting', `closed (${reason}); retrying in ${(this.backoff / 1000).toFixed(1)} s`);
      setTimeout(() => this.open(), this.backoff);
      this.backoff = Math.min(2 * this.backoff, MAX_BACKOFF_MS);
    };
  }

  setState(state, detail) {
    this.state = state;
    this.handlers.onStatus(state, detail);
  }

  /** Closes for good (no reconnection); code 1000. */
  close() {
    this.reconnect = false;
    this.socket?.close(1000);
  }

  /**
   * Sends a command with a fresh id; resolves with its reply, rejects with an Error carrying
   * the server's code when it is refused.
   */
  request(command) {
    if (!this.socket || this.socket.readyState !== OPEN) {
      return Promise.reject(new Error('not connected'));
    }
    const id = this.nextId++;
    return new Promise((resolve, reject) => {
      const timer = setTimeout(() => {
        this.pending.delete(id);
        reject(new Error(`no reply to ${command.type} within ${REPLY_TIMEOUT_MS / 1000} s`));
      }, REPLY_TIMEOUT_MS);
      this.pending.set(id, { resolve, reject, timer });
      this.socket.send(JSON.stringify({ ...command, id }));
    });
  }

  /** Sends a command whose reply nobody waits for (a drag's stream of updates); errors still arrive. */
  post(command) {
    if (this.socket && this.socket.readyState === OPEN) this.socket.send(JSON.stringify(command));
  }
}
