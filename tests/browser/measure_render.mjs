// Render speed of the viewer in headless Chromium (software WebGL) at 1280 x 720, for 64^2,
// 128^2 and 256^2 cloths: frames drawn per second, server frames applied per second, how far
// the shown frame trails the newest one, and how fast a command sent from the page is answered.
//
//   node tests/browser/measure_render.mjs [--seconds S]
import { clothScene, launchBrowser, startServer, stopServer } from './support.mjs';

const seconds = Number(process.argv[process.argv.indexOf('--seconds') + 1]) || 6;
const rows = [];
const browser = await launchBrowser();
for (const n of [64, 128, 256]) {
  // The same 1 m cloth at every resolution (the same screen area), with particles heavy enough
  // (the stable step depends on k / m only) that the simulation keeps real time, under weak
  // gravity and a light wind so that it neither tears its springs nor stops moving: the page
  // is measured, not the solver. Two simulation threads only at 256^2: the pool's spinning
  // thread would take a core the browser needs.
  const scene = clothScene(n, { material: 'silk', pins: 'top_edge', particle_mass: 0.02, gravity: [0, -0.5, 0],
    wind: { model: 'viscous', velocity: [0, 0, 2], coefficient: 0.002 } }, { integrator: { dt: 1 / 60 } });
  const server = await startServer(scene, 0, ['--threads', n >= 256 ? '2' : '1']);
  const page = await browser.newPage({ viewport: { width: 1280, height: 720 } });
  await page.goto(`http://127.0.0.1:${server.port}/`);
  await page.waitForFunction(() => window.drape?.counters.framesApplied > 0, null, { timeout: 60000 });
  await page.waitForTimeout(15000); // let the quality and stream control settle
  const sample = () => page.evaluate(() => ({ t: performance.now(), ...window.drape.counters }));
  const a = await sample();
  const lags = [];
  const latencies = [];
  const end = Date.now() + seconds * 1000;
  while (Date.now() < end) {
    // The shown frame against the server's newest (from the newest stats message).
    lags.push(await page.evaluate(() => (window.drape.latestStats?.frame ?? 0) - window.drape.counters.lastFrame));
    latencies.push(await page.evaluate(async () => {
      const t0 = performance.now();
      await window.drape.request({ type: 'subscribe' }); // answered at once, changes nothing
      return performance.now() - t0;
    }));
    await page.waitForTimeout(250);
  }
  const b = await sample();
  const dt = (b.t - a.t) / 1000;
  const stats = await page.evaluate(() => window.drape.latestStats);
  const stream = await page.evaluate(() => ({ rate: window.drape.stream.rate, encoding: window.drape.stream.encoding, quality: document.getElementById('quality').textContent }));
  latencies.sort((x, y) => x - y);
  rows.push({
    cloth: `${n}x${n}`,
    render_fps: +((b.rendered - a.rendered) / dt).toFixed(1),
    frames_applied_per_s: +((b.framesApplied - a.framesApplied) / dt).toFixed(1),
    max_frames_behind: Math.max(...lags),
    command_ms_p50: +latencies[Math.floor(latencies.length / 2)].toFixed(1),
    command_ms_max: +latencies[latencies.length - 1].toFixed(1),
    subscribed: `${stream.rate} frames/s ${stream.encoding}`,
    server_fps: +stats.fps.toFixed(1),
    server_step_ms: +stats.step_ms.toFixed(1),
    quality: stream.quality,
  });
  await page.close();
  await stopServer(server);
}
await browser.close();
console.table(rows);
