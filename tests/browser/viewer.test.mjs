// The viewer in a real browser (headless Chromium, software WebGL) against a real server.
// Screenshots go to artifacts/browser/.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { mkdirSync } from 'node:fs';
import path from 'node:path';

import { clothScene, launchBrowser, repo, startServer, stopServer, waitFor } from './support.mjs';

const artifacts = path.join(repo, 'artifacts/browser');
mkdirSync(artifacts, { recursive: true });

let server;
let browser;
let page;
const scene = clothScene(64);

// The cloth's pixels in the picture: its checker colours are the only reddish or bluish-red
// ones on screen (background, ground and obstacles are grey). Returns count and mean x, y.
async function clothPixels() {
  const { width, height, data } = await page.evaluate(() => window.drape.pixels());
  let count = 0;
  let sx = 0;
  let sy = 0;
  for (let y = 0; y < height; y++) {
    for (let x = 0; x < width; x++) {
      const k = 4 * (y * width + x);
      const [r, g, b] = [data[k], data[k + 1], data[k + 2]];
      if (r > g + 25 && r > b + 25) {
        count++;
        sx += x / width;
        sy += y / height;
      }
    }
  }
  return { count, x: count ? sx / count : NaN, y: count ? sy / count : NaN };
}

async function screenshot(name) {
  await page.screenshot({ path: path.join(artifacts, `${name}.png`) });
}

// The input of the lil-gui controller labelled `name` (lil-gui labels its inputs).
function control(name) {
  return page.getByLabel(name, { exact: true });
}

// Types a value into a number field of the panel, as a user does.
async function enter(name, value) {
  await control(name).fill(String(value));
  await control(name).press('Enter');
}

// The mouse is on the cloth's picture, where a press grabs it: the page's own pick there finds
// cloth 0, not an obstacle, the obstacle gizmo or nothing.
async function aimsAtTheCloth(x, y) {
  const picked = await page.evaluate(([px, py]) => window.drape.pickAt(px, py), [x, y]);
  assert.deepEqual(picked, { cloth: 0 }, `a press at (${x.toFixed(1)}, ${y.toFixed(1)}) would act on ${JSON.stringify(picked)}`);
}

before(async () => {
  server = await startServer(scene);
  browser = await launchBrowser();
  page = await browser.newPage({ viewport: { width: 1280, height: 720 } });
  page.on('pageerror', (error) => console.error('page error:', error.message));
  await page.goto(`http://127.0.0.1:${server.port}/`);
});

after(async () => {
  await browser?.close();
  if (server) await stopServer(server);
});

test('the page draws the cloth from the server\'s frames', async () => {
  await waitFor(page, () => window.drape.counters.framesApplied > 5 && window.drape.connection === 'connected', null, 'frames');
  const state = await page.evaluate(() => window.drape.state);
  assert.equal(state.cloths[0].nx, 64);
  const pixels = await clothPixels();
  assert.ok(pixels.count > 2000, `the cloth should cover many pixels, got ${pixels.count}`);
  // The status shows the latest stats' contact figures (read together, between two messages): a
  // hanging cloth never touches itself.
  const row = await waitFor(page, () => window.drape.latestStats && {
    text: document.getElementById('contact').textContent,
    contact: window.drape.latestStats.cloths[0].contact,
  }, null, 'the contact row');
  assert.equal(row.contact.contacts, 0);
  assert.equal(row.text, `0 contacts, ${row.contact.ms.toFixed(1)} ms`);
  await screenshot('1-cloth');
});

test('wind set in the panel blows the cloth downwind, in the frames and in the picture', async () => {
  const before = await page.evaluate(() => window.drape.centroid(0));
  const pictureBefore = await clothPixels();
  await enter('direction (°)', 0); // along +x: to the right on screen
  await enter('coefficient', 0.004);
  await enter('wind speed (m/s)', 8);
  await control('wind on').check();
  await waitFor(page, () => window.drape.state.cloths[0].wind.model === 'viscous' && window.drape.state.cloths[0].wind.velocity[0] > 7,
    null, 'the wind in the server state');
  const x = await waitFor(page, (x0) => {
    const c = window.drape.centroid(0);
    return c[0] > x0 + 0.05 ? c[0] : false;
  }, before[0], 'the cloth to move downwind');
  assert.ok(x > before[0] + 0.05);
  const pictureAfter = await clothPixels();
  assert.ok(pictureAfter.x > pictureBefore.x + 0.01, `cloth pixels should move right: ${pictureBefore.x} -> ${pictureAfter.x}`);
  assert.equal(await page.evaluate(() => window.drape.view.windArrow.visible), true);
  await screenshot('2-wind');
  await control('wind on').uncheck();
  await waitFor(page, () => window.drape.state.cloths[0].wind.model === 'none', null, 'the wind off');
});

test('a sphere added from the panel appears in the state and the picture', async () => {
  await page.getByRole('button', { name: 'add sphere' }).click();
  await waitFor(page, () => window.drape.state.obstacles.length === 1 && window.drape.view.obstacles.size === 1, null, 'the sphere');
  const obstacle = await page.evaluate(() => window.drape.state.obstacles[0]);
  assert.equal(obstacle.shape, 'sphere');
  await screenshot('3-sphere');
});

test('two viewers see the same cloth, and a change made in one shows in the other', async () => {
  const other = await browser.newPage({ viewport: { width: 800, height: 600 } });
  try {
    await other.goto(`http://127.0.0.1:${server.port}/`);
    await waitFor(other, () => window.drape.counters.framesApplied > 2, null, 'frames in the second viewer');
    await page.getByLabel('preset', { exact: true }).selectOption('knit');
    await waitFor(other, () => window.drape.state.cloths[0].fabric?.preset === 'knit', null, 'the change in the other viewer');
    assert.equal(await other.getByLabel('preset', { exact: true }).inputValue(), 'knit');
    // The fabric's values and its source show in the panel, in physical units.
    assert.equal(Number(await other.getByLabel('density (kg/m²)', { exact: true }).inputValue()), 0.2);
    assert.match(await other.getByLabel('source', { exact: true }).inputValue(), /seed's knit/);
    // Buckling toggles from the panel: off, the knit is no longer the preset.
    assert.equal(await other.getByLabel('buckling', { exact: true }).isChecked(), true);
    await control('buckling').uncheck();
    await waitFor(other, () => window.drape.state.cloths[0].fabric?.buckling === false, null, 'buckling off in the other viewer');
    assert.equal(await other.getByLabel('buckling', { exact: true }).isChecked(), false);
    assert.equal(await other.getByLabel('preset', { exact: true }).inputValue(), 'custom');
    // Back to the per-spring canvas, rebuilt at rest: the soft knit swings into folds that would
    // lie between the camera and the particle the next test aims at.
    await page.evaluate(() => window.drape.request({ type: 'reset', cloth: 0, material: 'canvas' }));
    await waitFor(other, () => window.drape.state.cloths[0].material === 'canvas' && !window.drape.state.cloths[0].fabric,
      null, 'the canvas again');
    assert.equal(await other.evaluate(() => window.drape.state.obstacles.length), 1); // the sphere too
    const viewers = await waitFor(page, () => window.drape.latestStats?.clients === 2 && window.drape.latestStats.clients,
      null, 'two viewers in the stats');
    assert.equal(viewers, 2);
    await other.screenshot({ path: path.join(artifacts, '3b-second-viewer.png') });
  } finally {
    await other.close();
  }
});

test('dragging the cloth with the mouse grabs a particle and pulls it', async () => {
  await page.getByLabel('selected', { exact: true }).selectOption('none'); // no obstacle gizmo in the way
  const particle = 40 * 64 + 12; // left of the middle, away from the sphere
  await waitFor(page, () => window.drape.counters.framesApplied > 0, null, 'frames');
  // Paused (from the panel) while aiming, so that the cloth is where the page shows it.
  await page.getByRole('button', { name: 'pause' }).click();
  await waitFor(page, () => window.drape.state.paused, null, 'the pause');
  await page.waitForFunction((f) => window.drape.counters.lastFrame >= f, (await page.evaluate(() => window.drape.state.frame)));
  const start = await page.evaluate((k) => window.drape.particle(0, k), particle);
  const [x, y] = await page.evaluate((k) => window.drape.screenOf(0, k), particle);
  await page.mouse.move(x, y);
  await aimsAtTheCloth(x, y);
  await page.mouse.down();
  await page.evaluate(() => window.drape.request({ type: 'resume' })); // the button is under the held mouse's way
  for (let step = 1; step <= 10; step++) await page.mouse.move(x - 15 * step, y + 4 * step);
  const grabbed = await waitFor(page, () => window.drape.state.cloths[0].pinned.find((p) => p.target), null, 'a grab in the state');
  // The nearest particle of the triangle under the mouse: within a cell or two of the aim.
  const [di, dj] = [(grabbed.particle % 64) - (particle % 64), Math.floor(grabbed.particle / 64) - Math.floor(particle / 64)];
  assert.ok(Math.hypot(di, dj) <= 3, `grabbed particle ${grabbed.particle}, aimed at ${particle}`);
  const moved = await waitFor(page, ([k, x0]) => {
    const p = window.drape.particle(0, k);
    return p[0] < x0 - 0.15 ? p : false;
  }, [grabbed.particle, start[0]], 'the grabbed particle to follow the mouse to the left');
  assert.ok(moved[0] < start[0] - 0.15);
  await screenshot('4-grab');
  await page.mouse.up();
  await waitFor(page, () => !window.drape.state.cloths[0].pinned.some((p) => p.target), null, 'the release');
});

test('the page reconnects after the server restarts and shows everything again', async () => {
  const port = server.port;
  await stopServer(server);
  await waitFor(page, () => window.drape.connection === 'reconnecting', null, 'the page to notice');
  await screenshot('5-disconnected');
  server = await startServer(scene, port);
  await waitFor(page, () => window.drape.connection === 'connected', null, 'the reconnection');
  const applied = await page.evaluate(() => window.drape.counters.framesApplied);
  await waitFor(page, (n) => window.drape.counters.framesApplied > n + 5 && window.drape.state.obstacles.length === 0,
    applied, 'frames from the new server (with its own state: no sphere)');
  const pixels = await clothPixels();
  assert.ok(pixels.count > 2000, `cloth pixels after reconnecting: ${pixels.count}`);
  await screenshot('6-reconnected');
});

test('the materials scene shows the four fabrics unlike each other after 3 s', async () => {
  await page.getByLabel('scene', { exact: true }).selectOption('materials');
  await waitFor(page, () => window.drape.state.scene === 'materials' && window.drape.state.cloths.length === 4, null,
    'the materials scene');
  const first = await page.evaluate(() => window.drape.state.frame);
  await waitFor(page, (f) => window.drape.counters.lastFrame >= f + 180, first, '3 s of frames');
  // Each fabric's lowest point, from the frames the page shows: canvas swings as a board, silk and
  // knit fall limp, rubber bounces; they spread over more than 5 cm.
  const lowest = await page.evaluate(() => window.drape.state.cloths.map((c) => {
    let low = Infinity;
    for (let k = 0; k < window.drape.vertexCount(c.id); k++) low = Math.min(low, window.drape.particle(c.id, k)[1]);
    return low;
  }));
  assert.ok(Math.max(...lowest) - Math.min(...lowest) > 0.05, `lowest points ${lowest}`);
  await screenshot('7-materials');
});

test('the round tablecloth drapes over the round table, drawn from its own vertices, and can be grabbed', async () => {
  await page.getByLabel('scene', { exact: true }).selectOption('tablecloth');
  await waitFor(page, () => window.drape.state.scene === 'tablecloth' && window.drape.view.cloths.size === 1 &&
    window.drape.view.cloths.get(0).hasFrame, null, 'the tablecloth scene');
  const cloth = await page.evaluate(() => window.drape.state.cloths[0]);
  assert.equal(cloth.shape.type, 'disc');
  // The mesh has the cut cloth's particles, not the lattice's.
  assert.equal(await page.evaluate(() => window.drape.vertexCount(0)), cloth.particles);
  assert.ok(cloth.particles < cloth.nx * cloth.ny);
  const first = await page.evaluate(() => window.drape.state.frame);
  await waitFor(page, (f) => window.drape.counters.lastFrame >= f + 150, first, '2.5 s of frames');
  // Draped: the middle rests on the top (y = 0), the rim hangs below it, and no vertex is inside
  // the table top (radius 0.5 m, 4 cm thick).
  const shape = await page.evaluate(() => {
    let low = Infinity;
    let inside = 0;
    for (let k = 0; k < window.drape.vertexCount(0); k++) {
      const [x, y, z] = window.drape.particle(0, k);
      low = Math.min(low, y);
      if (Math.hypot(x, z) < 0.5 - 1e-3 && y < -1e-3 && y > -0.04 + 1e-3) inside++;
    }
    return { low, inside };
  });
  assert.ok(shape.low < -0.15, `the rim should hang below the table: lowest ${shape.low}`);
  assert.equal(shape.inside, 0);
  await screenshot('8-tablecloth');
  // A grab names the lattice particle of the vertex under the mouse.
  await page.getByLabel('selected', { exact: true }).selectOption('none');
  // Paused (from the panel) while aiming, so that the swinging skirt is where the page shows it.
  await page.getByRole('button', { name: 'pause' }).click();
  await waitFor(page, () => window.drape.state.paused, null, 'the pause');
  await page.waitForFunction((f) => window.drape.counters.lastFrame >= f, (await page.evaluate(() => window.drape.state.frame)));
  // The front of the hanging skirt, facing the camera (which looks along -z): the vertex nearest
  // the viewer, 10 cm below the table top.
  const rim = await page.evaluate(() => {
    let best = -1;
    for (let k = 0; k < window.drape.vertexCount(0); k++) {
      const p = window.drape.particle(0, k);
      if (Math.abs(p[1] + 0.1) < 0.03 && (best < 0 || p[2] > window.drape.particle(0, best)[2])) best = k;
    }
    return best;
  });
  assert.ok(rim >= 0, 'a vertex of the skirt');
  const [x, y] = await page.evaluate((k) => window.drape.screenOf(0, k), rim);
  await page.mouse.move(x, y);
  await aimsAtTheCloth(x, y);
  await page.mouse.down();
  await page.evaluate(() => window.drape.request({ type: 'resume' })); // the button is under the held mouse's way
  for (let step = 1; step <= 5; step++) await page.mouse.move(x + 10 * step, y + 10 * step);
  const grabbed = await waitFor(page, () => window.drape.state.cloths[0].pinned.find((p) => p.target), null, 'a grab of the tablecloth');
  const lattice = await page.evaluate(() => window.drape.state.cloths[0].nx);
  const aimed = await page.evaluate((k) => window.drape.particleOf(0, k), rim);
  const [di, dj] = [(grabbed.particle % lattice) - (aimed % lattice), Math.floor(grabbed.particle / lattice) - Math.floor(aimed / lattice)];
  assert.ok(Math.hypot(di, dj) <= 3, `grabbed particle ${grabbed.particle}, aimed at vertex ${rim} = particle ${aimed}`);
  await page.mouse.up();
  await waitFor(page, () => !window.drape.state.cloths[0].pinned.some((p) => p.target), null, 'the release');
});

test('an implicit method chosen in the panel steps the cloth, and the status shows its Newton work', async () => {
  // The nail scene (32 x 32) at one BDF2 step per frame.
  await page.getByLabel('scene', { exact: true }).selectOption('nail');
  await waitFor(page, () => window.drape.state.scene === 'nail', null, 'the nail scene');
  // The method first: one RK4 step a frame would diverge (and pause the world).
  await page.getByLabel('method', { exact: true }).selectOption('bdf2');
  await control('auto substeps').uncheck();
  await enter('substeps', 1);
  await enter('Newton iterations', 30);
  await waitFor(page, () => {
    const s = window.drape.state.integrator;
    return s.method === 'bdf2' && s.newton_iterations === 30 && s.substeps === 1 && !window.drape.state.paused;
  }, null, 'BDF2 at one step per frame and its iteration limit in the server state');
  // Stats of a frame stepped by BDF2: Newton's iterations and solve time, shown in the status.
  const seen = await waitFor(page, () => {
    const s = window.drape.latestStats;
    return s && s.newton && s.newton.iterations > 0 && { newton: s.newton, text: document.getElementById('newton').textContent };
  }, null, 'Newton work in the stats');
  assert.ok(seen.newton.solve_ms > 0, `solve time ${seen.newton.solve_ms}`);
  assert.match(seen.text, /^\d+\.\d iterations, \d+\.\d\d ms solve per frame/);
  // The cloth goes on: frames keep coming, and it is not declared diverged.
  const first = await page.evaluate(() => window.drape.counters.lastFrame);
  await waitFor(page, (f) => window.drape.counters.lastFrame >= f + 10, first, '10 frames stepped by BDF2');
  assert.equal(await page.evaluate(() => window.drape.latestStats.divergences), 0);
  // Conjugate gradients for its linear solves, picked in the panel: the status counts their iterations.
  await page.getByLabel('linear solver', { exact: true }).selectOption('cg');
  await waitFor(page, () => window.drape.state.integrator.linear_solver === 'cg', null, 'cg in the server state');
  const cg = await waitFor(page, () => {
    const s = window.drape.latestStats;
    return s && s.newton.cg_iterations > 0 && { newton: s.newton, text: document.getElementById('newton').textContent };
  }, null, 'conjugate-gradient iterations in the stats');
  assert.match(cg.text, /^\d+\.\d iterations \(\d+ CG\), \d+\.\d\d ms solve per frame/);
  assert.equal(await page.evaluate(() => window.drape.latestStats.divergences), 0);
  await screenshot('9-bdf2');
  await page.getByLabel('linear solver', { exact: true }).selectOption('cholesky');
  await page.getByLabel('method', { exact: true }).selectOption('rk4');
  await control('auto substeps').check();
  await waitFor(page, () => window.drape.state.integrator.method === 'rk4' && window.drape.state.integrator.substeps === 'auto',
    null, 'RK4 in auto substeps again');
  await waitFor(page, () => document.getElementById('newton').textContent === '–', null, 'the Newton row emptied');
});
