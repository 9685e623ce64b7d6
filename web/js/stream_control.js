// Asking the server for no more than this page can take in and draw.
//
// Every two seconds the page compares the frames it received, applied and rendered. Frames
// that arrive faster than they are drawn are wasted bandwidth, so the subscribed rate drops to
// what is drawn; when everything keeps up the rate climbs back towards the server's. Large
// cloths (over 16,384 particles in all) use the 16-bit encoding, half the bytes of float32.
// A lagging notice from the server (its send buffer for this page is full) halves the rate.
import { command } from './protocol.js';

const PERIOD_MS = 2000;
const MIN_RATE = 5; // frames/s
const Q16_PARTICLES = 16384;

export class StreamControl {
  constructor(connection, counters, notify) {
    this.connection = connection;
    this.counters = counters;
    this.notify = notify;
    this.serverRate = 60;
    this.reset();
  }

  reset() {
    this.rate = this.serverRate;
    this.encoding = 'f32';
    this.last = null;
    this.measured = { render: 0, applied: 0, received: 0 };
  }

  setServerRate(rate) {
    this.serverRate = rate;
    this.reset();
  }

  setState(state) {
    const particles = state.cloths.reduce((n, c) => n + c.nx * c.ny, 0);
    const encoding = particles > Q16_PARTICLES ? 'q16' : 'f32';
    if (encoding !== this.encoding) {
      this.encoding = encoding;
      this.subscribe();
    }
  }

  lagging(isLagging) {
    if (!isLagging) return;
    this.rate = Math.max(MIN_RATE, this.rate / 2);
    this.subscribe();
  }

  tick(now) {
    const c = this.counters;
    if (!this.last) {
      this.last = { now, rendered: c.rendered, applied: c.framesApplied, received: c.framesReceived };
      return;
    }
    const dt = (now - this.last.now) / 1000;
    if (dt * 1000 < PERIOD_MS) return;
    const render = (c.rendered - this.last.rendered) / dt;
    const applied = (c.framesApplied - this.last.applied) / dt;
    const received = (c.framesReceived - this.last.received) / dt;
    this.measured = { render, applied, received };
    this.onMeasured?.(this.measured);
    this.last = { now, rendered: c.rendered, applied: c.framesApplied, received: c.framesReceived };
    let rate = this.rate;
    if (render < 0.9 * rate) rate = Math.max(MIN_RATE, Math.floor(render)); // drawing is the bottleneck
    else if (render > 1.2 * rate && received >= 0.9 * rate) rate = Math.min(this.serverRate, Math.ceil(rate * 1.5));
    if (Math.abs(rate - this.rate) >= 0.1 * this.rate) {
      this.rate = rate;
      this.subscribe();
    }
  }

  subscribe() {
    this.connection
      .request(command('subscribe', { rate: this.rate, encoding: this.encoding }))
      .catch((error) => this.notify('error', `subscribe: ${error.message}`));
  }
}
