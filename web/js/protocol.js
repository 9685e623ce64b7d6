// The Drape protocol for JavaScript: frame decoding and command building. Pure (no DOM, no
// sockets), shared by the viewer and by Node scripts; tested against protocol/fixtures.
// The normative description is protocol/PROTOCOL.md.

export const SUBPROTOCOL = 'drape.1';
export const VERSION = 1;

// Binary frames: a 64-byte little-endian header, then the positions.
export const FRAME_MAGIC = 0x46505244; // "DRPF" read as a little-endian uint32
export const HEADER_BYTES = 64;
export const ENCODING = Object.freeze({ f32: 0, q16: 1 });
export const FLAGS = Object.freeze({ diverged: 1, asleep: 2 });

/**
 * Reads a frame's header.
 * @param {ArrayBuffer} buffer one binary WebSocket message
 * @returns {{version:number, encoding:number, frame:number, cloth:number, time:number,
 *   vertexCount:number, headerBytes:number, lo:number[], hi:number[], flags:number}}
 *   time in s, bounds lo/hi in m
 */
export function decodeFrameHeader(buffer) {
  if (buffer.byteLength < HEADER_BYTES) throw new Error('frame shorter than the 64-byte header');
  const view = new DataView(buffer);
  if (view.getUint32(0, true) !== FRAME_MAGIC) throw new Error('not a Drape frame (bad magic)');
  const header = {
    version: view.getUint16(4, true),
    encoding: view.getUint16(6, true),
    frame: view.getUint32(8, true),
    cloth: view.getUint32(12, true),
    time: view.getFloat64(16, true),
    vertexCount: view.getUint32(24, true),
    headerBytes: view.getUint32(28, true),
    lo: [view.getFloat32(32, true), view.getFloat32(36, true), view.getFloat32(40, true)],
    hi: [view.getFloat32(44, true), view.getFloat32(48, true), view.getFloat32(52, true)],
    flags: view.getUint32(56, true),
  };
  if (header.encoding !== ENCODING.f32 && header.encoding !== ENCODING.q16) throw new Error('unknown frame encoding');
  if (buffer.byteLength !== frameBytes(header.encoding, header.vertexCount, header.headerBytes)) {
    throw new Error('frame size does not match its vertex count');
  }
  return header;
}

/** Total size of a frame of n vertices, bytes. */
export function frameBytes(encoding, n, headerBytes = HEADER_BYTES) {
  return headerBytes + (encoding === ENCODING.f32 ? 12 * n : Math.ceil((6 * n) / 4) * 4);
}

/**
 * A frame's positions, n x 3 interleaved x, y, z in m.
 * f32 frames are viewed in place (no copy); q16 frames are decoded into `out` when it is a
 * Float32Array of 3n values (so a viewer allocates nothing per frame), else into a new array:
 * x = lo + q (hi - lo) / 65535, within (hi - lo) / 131070 of the float32 position.
 */
export function framePositions(buffer, header, out = null) {
  const n = header.vertexCount;
  if (header.encoding === ENCODING.f32) return new Float32Array(buffer, header.headerBytes, 3 * n);
  const q = new Uint16Array(buffer, header.headerBytes, 3 * n);
  const positions = out && out.length === 3 * n ? out : new Float32Array(3 * n);
  for (let a = 0; a < 3; a++) {
    const lo = header.lo[a];
    const step = (header.hi[a] - lo) / 65535;
    for (let k = a; k < 3 * n; k += 3) positions[k] = lo + q[k] * step;
  }
  return positions;
}

/** Header and positions of one frame (see framePositions for `out`). */
export function decodeFrame(buffer, out = null) {
  const header = decodeFrameHeader(buffer);
  return { header, positions: framePositions(buffer, header, out) };
}

// Commands. Each builder returns a plain message object; `send` in connection.js adds an id.
// Field names, units and ranges: PROTOCOL.md's field reference.
export const COMMANDS = Object.freeze([
  'get_state', 'set_params', 'set_material', 'add_cloth', 'reset', 'remove_cloth', 'pause', 'resume', 'step',
  'set_integrator', 'set_cloth_contact', 'add_obstacle', 'update_obstacle', 'remove_obstacle', 'pin', 'unpin', 'grab', 'release',
  'subscribe', 'load_scene', 'snapshot', 'restore',
]);

/** A command of that type with those fields; unknown types are a programming error. */
export function command(type, fields = {}) {
  if (!COMMANDS.includes(type)) throw new Error(`unknown command type "${type}"`);
  if ('type' in fields) throw new Error('fields may not contain "type"');
  return { type, ...fields };
}

/**
 * Parses a text message from the server.
 * @returns {object} the message, with at least a string `type`
 */
export function parseMessage(text) {
  const message = JSON.parse(text);
  if (message === null || typeof message !== 'object' || typeof message.type !== 'string') {
    throw new Error('server message without a type');
  }
  return message;
}

/**
 * A reply as a result: the message for ok replies, an Error carrying code and message for
 * refusals (so `await` can throw them).
 */
export function replyResult(reply) {
  if (reply.ok) return reply;
  const error = new Error(`${reply.command ?? 'command'} refused (${reply.code}): ${reply.message}`);
  error.code = reply.code;
  error.field = reply.field;
  return error;
}

/** The mean of each axis of an n x 3 position array (m): the cloth's centre of mass. */
export function centroid(positions) {
  const c = [0, 0, 0];
  const n = positions.length / 3;
  for (let k = 0; k < positions.length; k += 3) {
    c[0] += positions[k];
    c[1] += positions[k + 1];
    c[2] += positions[k + 2];
  }
  return c.map((v) => v / n);
}
