// Asking the server for no more than this page can take in and draw.
//
// Every two seconds the page compares the frames it received, applied and rendered. Frames
// that arrive faster than they are drawn are wasted bandwidth, so the subscribed rate drops to
// what is drawn; when everything keeps up the rate climbs back towards the server's. Large
// cloths (over 16,384 particles in all) use the 16-bit encoding, half the bytes of float32.
// A lagging notice from the server (its send buffer for this page is full) halves the rate.
// The round trip of a small request, measured every period, shows frames queued in the
// connection ahead of it: above 250 ms the rate drops too, whatever the other counts say.
import { command } from './protocol.js';

const PERIOD_MS = 2000;
const MIN_RATE = 1; // frames/s
const Q16_PARTICLES = 16384;
const MAX_ROUND_TRIP_MS = 250;
const START_BYTES_PER_S = 6e6;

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
    this.particles = 0;
    this.last = null;
    this.measured = { render: 0, applied: 0, received: 0, roundTrip: 0 };
    this.roundTrip = 0;
  }

  // Times a request that the server answers at once (a subscribe that changes nothing).
  probe() {
    const t0 = performance.now();
    this.connection.request(command('subscribe', {})).then(() => {
      this.roundTrip = performance.now() - t0;
    }, () => {});
  }

  setServerRate(rate) {
    this.serverRate = rate;
    this.reset();
  }

  // A new state: when the cloths' size changes, start from a rate whose bytes fit a modest
  // budget (a browser takes in a few tens of MB/s at best, and frames it cannot draw only queue
  // up ahead of everything else), then let the measurements raise it.
  setState(state) {
    const particles = state.cloths.reduce((n, c) => n + c.nx * c.ny, 0);
    if (particles === this.particles) return;
    this.particles = particles;
    this.encoding = particles > Q16_PARTICLES ? 'q16' : 'f32';
    const frameBytes = 64 * state.cloths.length + particles * (this.encoding === 'q16' ? 6 : 12);
    this.rate = Math.max(MIN_RATE, Math.min(this.serverRate, Math.floor(START_BYTES_PER_S / frameBytes)));
    this.last = null;
    this.subscribe();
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
    this.measured = { render, applied, received, roundTrip: this.roundTrip };
    this.onMeasured?.(this.measured);
    this.probe();
    this.last = { now, rendered: c.rendered, applied: c.framesApplied, received: c.framesReceived };
    let rate = this.rate;
    if (this.roundTrip > MAX_ROUND_TRIP_MS) rate = Math.max(MIN_RATE, Math.floor(0.6 * Math.min(rate, received))); // a backlog
    else if (render < 0.9 * rate) rate = Math.max(MIN_RATE, Math.floor(render)); // drawing is the bottleneck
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
