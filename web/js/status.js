// The status overlay: connection, simulation speed, stability, energy plot and messages.

const MESSAGE_SECONDS = { error: 8, warning: 10, info: 4 };

export class Status {
  constructor(doc) {
    this.doc = doc;
    this.el = (id) => doc.getElementById(id);
    this.lastCounters = null;
    this.lastTime = performance.now();
  }

  connection(state, detail) {
    const el = this.el('connection');
    el.className = `state ${state}`;
    el.textContent = detail ? `${state}: ${detail}` : state;
  }

  /** A stats message, and this page's own counters (frames received, applied, rendered). */
  stats(s, counters) {
    const now = performance.now();
    const dt = (now - this.lastTime) / 1000;
    const c = { ...counters };
    if (this.lastCounters && dt > 0) {
      const rate = (key) => ((c[key] - this.lastCounters[key]) / dt).toFixed(0);
      this.el('view-fps').textContent = `${rate('rendered')} fps, ${rate('framesApplied')} frames/s`;
      this.el('stream').textContent = `${((c.bytesReceived - this.lastCounters.bytesReceived) / dt / 1e6).toFixed(1)} MB/s`;
    }
    this.lastCounters = c;
    this.lastTime = now;
    const cloth = s.cloths[0];
    this.el('sim-fps').textContent = `${s.fps.toFixed(1)} fps${s.paused ? ' (paused)' : ''}, ${s.realtime_factor.toFixed(2)}× real time`;
    this.el('step-ms').textContent = `${s.step_ms.toFixed(2)} ms per frame`;
    this.el('substeps').textContent = cloth ? `${cloth.substeps} (dt ${cloth.dt.toExponential(2)} s)` : '–';
    this.el('stable-dt').textContent = stableStepText(cloth);
    this.el('newton').textContent = newtonText(s.newton);
    this.el('contact').textContent = contactText(s.cloths);
    this.el('particles').textContent = `${s.particles}`;
    this.el('viewers').textContent = `${s.clients}`;
    if (s.divergences > 0) this.el('sim-fps').textContent += ` — ${s.divergences} divergence(s)`;
  }

  quality(text) {
    this.el('quality').textContent = text;
  }

  message(kind, text) {
    const box = this.el('messages');
    const div = this.doc.createElement('div');
    div.className = `message ${kind}`;
    div.textContent = text;
    box.appendChild(div);
    while (box.children.length > 4) box.removeChild(box.firstChild);
    setTimeout(() => div.remove(), MESSAGE_SECONDS[kind] * 1000);
  }
}

/** The stable-step estimate; the implicit methods have none (null: stable at every step). */
export function stableStepText(cloth) {
  if (!cloth) return '–';
  return cloth.stable_dt === null ? 'none (implicit)' : `${cloth.stable_dt.toExponential(2)} s`;
}

/** The implicit methods' Newton work per frame (stats' `newton`); a dash for the explicit ones. */
export function newtonText(newton) {
  if (!newton || newton.iterations === 0) return '–';
  const failed = newton.failures > 0 ? `, ${newton.failures} retried` : '';
  const cg = newton.cg_iterations > 0 ? ` (${newton.cg_iterations.toFixed(0)} CG)` : '';
  return `${newton.iterations.toFixed(1)} iterations${cg}, ${newton.solve_ms.toFixed(2)} ms solve per frame${failed}`;
}

/** The last frame's contacts between cloth surfaces, all cloths together (stats' per-cloth `contact`). */
export function contactText(cloths) {
  const sum = (key) => cloths.reduce((total, c) => total + c.contact[key], 0);
  const fallbacks = sum('fallbacks');
  return `${sum('contacts')} contacts, ${sum('ms').toFixed(1)} ms${fallbacks > 0 ? `, ${fallbacks} fallbacks` : ''}`;
}

/** A small line plot of the last values (total energy, J). */
export class EnergyPlot {
  constructor(canvas, capacity = 200) {
    this.canvas = canvas;
    this.values = [];
    this.capacity = capacity;
  }

  add(value) {
    this.values.push(value);
    if (this.values.length > this.capacity) this.values.shift();
    this.draw();
  }

  draw() {
    const g = this.canvas.getContext('2d');
    const { width, height } = this.canvas;
    g.clearRect(0, 0, width, height);
    if (this.values.length < 2) return;
    const lo = Math.min(...this.values);
    const hi = Math.max(...this.values);
    const span = hi - lo || Math.abs(hi) || 1;
    g.strokeStyle = '#56ccf2';
    g.lineWidth = 1.5;
    g.beginPath();
    this.values.forEach((v, k) => {
      const x = (k / (this.capacity - 1)) * width;
      const y = height - 4 - ((v - lo) / span) * (height - 8);
      if (k === 0) g.moveTo(x, y);
      else g.lineTo(x, y);
    });
    g.stroke();
    g.fillStyle = '#9aa3ad';
    g.fillText(hi.toPrecision(4), 4, 10);
    g.fillText(lo.toPrecision(4), 4, height - 2);
  }
}
