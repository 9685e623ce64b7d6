// The Drape viewer: connects to the server that serves this page, draws the newest frame of
// every cloth at display rate, and asks for the frame rate and encoding it can keep up with.
import * as THREE from 'three';
import { Connection } from './connection.js';
import { ENCODING, centroid, decodeFrameHeader, framePositions } from './protocol.js';
import { WorldView } from './world_view.js';
import { Interaction } from './interaction.js';
import { Panel } from './panel.js';
import { EnergyPlot, Status } from './status.js';
import { StreamControl } from './stream_control.js';

const container = document.getElementById('viewport');
const view = new WorldView(container);
const status = new Status(document);
const energy = new EnergyPlot(document.getElementById('energy'));
const url = `${location.protocol === 'https:' ? 'wss' : 'ws'}://${location.host}/ws`;

let state = null;
let latestStats = null; // the newest stats message
const latest = new Map(); // cloth id -> newest unapplied frame buffer (latest frame wins)
const q16Buffers = new Map(); // cloth id -> reused Float32Array for decoded q16 frames
// Frames are counted by index (a frame of several cloths counts once).
const counters = { framesReceived: 0, framesApplied: 0, bytesReceived: 0, rendered: 0, lastFrame: -1, lastReceived: -1 };

const connection = new Connection(url, {
  onStatus: (s, detail) => {
    status.connection(s, detail);
    if (s === 'connected') stream.reset();
  },
  onFrame: (buffer) => {
    const header = decodeFrameHeader(buffer);
    latest.set(header.cloth, { buffer, header });
    if (header.frame !== counters.lastReceived) counters.framesReceived++;
    counters.lastReceived = header.frame;
    counters.bytesReceived += buffer.byteLength;
  },
  onMessage: (message) => handle(message),
});
const interaction = new Interaction(view, connection, (id) => {
  panel.params.obstacle = id ?? -1;
  panel.obstacleController.updateDisplay();
  if (state) view.setState(state, id);
});
const panel = new Panel(connection, interaction, (kind, text) => status.message(kind, text));
const stream = new StreamControl(connection, counters, (kind, text) => status.message(kind, text));
stream.onMeasured = ({ render }) => status.quality(view.adaptQuality(render));

function handle(message) {
  switch (message.type) {
    case 'hello':
      // A new session (also after a reconnection): the server sends everything again.
      for (const id of [...view.cloths.keys()]) view.removeCloth(id);
      latest.clear();
      stream.setServerRate(message.rate);
      break;
    case 'state':
      state = message;
      if (interaction.selected !== null && !state.obstacles.some((o) => o.id === interaction.selected)) interaction.select(null);
      view.setState(state, interaction.selected);
      panel.setState(state);
      stream.setState(state);
      break;
    case 'topology':
      view.setTopology(message);
      break;
    case 'stats':
      latestStats = message;
      status.stats(message, counters);
      energy.add(message.cloths.reduce((sum, c) => sum + c.energy.total, 0));
      break;
    case 'event':
      if (message.event === 'diverged') status.message('warning', message.message);
      break;
    case 'lagging':
      stream.lagging(message.lagging);
      break;
    case 'reply':
      if (!message.ok) status.message('error', `${message.command ?? 'message'}: ${message.message}`);
      break;
  }
}

// Display loop: apply the newest frame of each cloth (if any came), render, count.
function animate() {
  let applied = false;
  for (const [id, { buffer, header }] of latest) {
    const out = header.encoding === ENCODING.q16 ? q16Buffers.get(id) : null;
    const positions = framePositions(buffer, header, out);
    if (header.encoding === ENCODING.q16) q16Buffers.set(id, positions);
    if (view.applyFrame(id, positions)) {
      applied = true;
      counters.lastFrame = header.frame;
    }
  }
  if (applied) counters.framesApplied++;
  latest.clear();
  view.render();
  counters.rendered++;
  stream.tick(performance.now());
  requestAnimationFrame(animate);
}
requestAnimationFrame(animate);

// For scripts and the browser test: read-only views of what the page shows.
window.drape = {
  get state() { return state; },
  get connection() { return connection.state; },
  get latestStats() { return latestStats; },
  request: (message) => connection.request(message),
  counters,
  stream,
  view,
  centroid(id) {
    const mesh = view.cloths.get(id);
    return mesh && mesh.hasFrame ? centroid(mesh.positions.array) : null;
  },
  // Vertices of a cloth's mesh, and the lattice particle (what commands name) of its vertex k.
  vertexCount: (id) => view.cloths.get(id).vertexCount,
  particleOf: (id, k) => view.particleOf(id, k),
  particle(id, k) {
    const a = view.cloths.get(id).positions.array;
    return [a[3 * k], a[3 * k + 1], a[3 * k + 2]];
  },
  // What a press at (x, y) (CSS pixels) would act on, a mouse test's check of its aim:
  // {cloth: id}, {obstacle: id}, {gizmo: true} (the obstacle gizmo has the pointer) or {}.
  pickAt(x, y) {
    const picked = interaction.pick({ clientX: x, clientY: y });
    if (picked.cloth) return { cloth: picked.cloth.object.userData.clothId };
    if (picked.obstacle) return { obstacle: picked.obstacle.object.userData.obstacleId };
    return picked;
  },
  // Screen position (CSS pixels) of a particle, for mouse tests.
  screenOf(id, k) {
    const a = view.cloths.get(id).positions.array;
    const v = new THREE.Vector3(a[3 * k], a[3 * k + 1], a[3 * k + 2]).project(view.camera);
    const rect = view.renderer.domElement.getBoundingClientRect();
    return [rect.left + ((v.x + 1) / 2) * rect.width, rect.top + ((1 - v.y) / 2) * rect.height];
  },
  // Renders now and reads the picture back: RGBA bytes of the drawing buffer, bottom row first.
  pixels() {
    view.render();
    const gl = view.renderer.getContext();
    const w = gl.drawingBufferWidth;
    const h = gl.drawingBufferHeight;
    const data = new Uint8Array(4 * w * h);
    gl.readPixels(0, 0, w, h, gl.RGBA, gl.UNSIGNED_BYTE, data);
    return { width: w, height: h, data: Array.from(data) };
  },
};
