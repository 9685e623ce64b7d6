// Shared by the browser test and the render measurement: a drape server as a child process and
// a headless Chromium (Debian's, driven by playwright-core; no browser download).
import { spawn } from 'node:child_process';
import { mkdtempSync, writeFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import path from 'node:path';
import { createRequire } from 'node:module';
import { fileURLToPath } from 'node:url';

const here = path.dirname(fileURLToPath(import.meta.url));
export const repo = path.resolve(here, '../..');
// playwright-core is a development dependency of web/ (npm ci there installs it).
const { chromium } = createRequire(path.join(repo, 'web/package.json'))('playwright-core');
export const drapeBinary = process.env.DRAPE_BINARY ?? path.join(repo, 'build/release/server/app/drape');
export const chromiumPath = process.env.DRAPE_CHROMIUM ?? '/usr/bin/chromium';

/** Writes a scene of one n x n cloth (1 m square, hanging from its top corners) and returns its path. */
export function clothScene(n, extra = {}, sceneFields = {}) {
  const dir = mkdtempSync(path.join(tmpdir(), 'drape-browser-'));
  const file = path.join(dir, `cloth${n}.json`);
  writeFileSync(file, JSON.stringify({
    name: `cloth ${n}x${n}`, sleep: false, ...sceneFields,
    cloths: [{ name: 'canvas', material: 'canvas', nx: n, ny: n, pins: 'top_corners', origin: [-0.5, 0.2, 0], ...extra }],
  }));
  return file;
}

/**
 * Starts `drape serve` on `port` (0: any free port) and resolves once it listens, with
 * {process, port}. The server's first line names the port.
 */
export function startServer(scene, port = 0, args = []) {
  return new Promise((resolve, reject) => {
    const child = spawn(drapeBinary, ['serve', '--port', String(port), '--scene', scene,
      '--web', path.join(repo, 'web'), '--scenes', path.join(repo, 'protocol/scenes'), ...args], { stdio: ['ignore', 'pipe', 'inherit'] });
    let out = '';
    const timer = setTimeout(() => reject(new Error(`drape serve did not start: ${out}`)), 20000);
    child.stdout.on('data', (chunk) => {
      out += chunk;
      const match = out.match(/127\.0\.0\.1:(\d+)\//);
      if (match) {
        clearTimeout(timer);
        resolve({ process: child, port: Number(match[1]) });
      }
    });
    child.on('exit', (code) => reject(new Error(`drape serve exited with ${code}: ${out}`)));
  });
}

/** Stops a server started by startServer and waits for it to exit. */
export function stopServer(server) {
  return new Promise((resolve) => {
    if (server.process.exitCode !== null) return resolve();
    server.process.removeAllListeners('exit');
    server.process.on('exit', () => resolve());
    server.process.kill('SIGTERM');
  });
}

export async function launchBrowser() {
  return chromium.launch({ executablePath: chromiumPath, headless: true, args: ['--disable-quic'] });
}

/** Polls fn in the page until it returns a truthy value; throws with `what` after timeoutMs. */
export async function waitFor(page, fn, arg, what, timeoutMs = 30000) {
  try {
    return await (await page.waitForFunction(fn, arg, { timeout: timeoutMs, polling: 100 })).jsonValue();
  } catch (error) {
    throw new Error(`timed out waiting for ${what}: ${error.message.split('\n')[0]}`);
  }
}
