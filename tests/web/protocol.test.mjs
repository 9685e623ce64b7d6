// The viewer's protocol module against protocol/fixtures (run: node --test tests/web/).
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { readFileSync } from 'node:fs';
import { fileURLToPath } from 'node:url';
import path from 'node:path';

import * as protocol from '../../web/js/protocol.js';

const here = path.dirname(fileURLToPath(import.meta.url));
const fixtures = path.join(here, '../../protocol/fixtures');
const read = (relative) => readFileSync(path.join(fixtures, relative));
const arrayBuffer = (bytes) => bytes.buffer.slice(bytes.byteOffset, bytes.byteOffset + bytes.byteLength);

test('golden frames decode to their description', () => {
  const cases = JSON.parse(read('frames/frames.json'));
  assert.equal(cases.length, 4);
  for (const c of cases) {
    const { header, positions } = protocol.decodeFrame(arrayBuffer(read(`frames/${c.file}`)));
    assert.equal(header.version, protocol.VERSION);
    assert.equal(header.encoding, protocol.ENCODING[c.encoding]);
    assert.equal(header.frame, c.frame);
    assert.equal(header.cloth, c.cloth);
    assert.equal(header.time, c.time);
    assert.equal(header.flags, c.flags);
    assert.equal(header.vertexCount, c.positions.length);
    c.positions.forEach((p, k) => {
      for (let a = 0; a < 3; a++) {
        assert.ok(header.lo[a] <= p[a] && p[a] <= header.hi[a], `${c.file}: bounds enclose vertex ${k}`);
        const bound = c.encoding === 'f32' ? Math.abs(p[a]) * 6e-8 : (header.hi[a] - header.lo[a]) / 131070 + 1e-7;
        assert.ok(Math.abs(positions[3 * k + a] - p[a]) <= bound, `${c.file} vertex ${k} axis ${a}`);
      }
    });
  }
});

test('f32 positions are a view of the message, not a copy', () => {
  const buffer = arrayBuffer(read('frames/f32_3x2.bin'));
  const { positions } = protocol.decodeFrame(buffer);
  assert.equal(positions.buffer, buffer);
  assert.equal(positions.byteOffset, protocol.HEADER_BYTES);
});

test('q16 frames decode into a reused array', () => {
  const buffer = arrayBuffer(read('frames/q16_3x2.bin'));
  const out = new Float32Array(18);
  const { positions } = protocol.decodeFrame(buffer, out);
  assert.equal(positions, out);
});

test('malformed frames are refused', () => {
  const bytes = new Uint8Array(read('frames/f32_3x2.bin'));
  assert.throws(() => protocol.decodeFrame(bytes.slice(0, 63).buffer), /shorter/);
  assert.throws(() => protocol.decodeFrame(bytes.slice(0, bytes.length - 4).buffer), /size/);
  const bad = bytes.slice();
  bad[0] = 0x58;
  assert.throws(() => protocol.decodeFrame(bad.buffer), /magic/);
});

test('the command list is the protocol\'s, and builders make the fixtures\' messages', () => {
  const valid = JSON.parse(read('messages/valid.json'));
  const types = new Set(valid.map((f) => f.message.type));
  assert.deepEqual([...protocol.COMMANDS].sort(), [...types].sort());
  for (const { message } of valid) {
    const { type, ...fields } = message;
    assert.deepEqual(protocol.command(type, fields), message);
  }
  assert.throws(() => protocol.command('explode'), /unknown command/);
});

test('refusals become errors with their code', () => {
  const error = protocol.replyResult({ type: 'reply', ok: false, command: 'set_params', code: 'out_of_range',
    message: 'damping: must be in [0, 1000] (got -1)', field: 'damping' });
  assert.ok(error instanceof Error);
  assert.equal(error.code, 'out_of_range');
  assert.equal(error.field, 'damping');
  const ok = { type: 'reply', ok: true, frame: 3 };
  assert.equal(protocol.replyResult(ok), ok);
});
