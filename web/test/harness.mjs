// Shared by the Playwright tests of the built page (honest, features):
// a local server for web/dist, fresh headless Chromium pages at a given
// size (a phone: touch, mobile viewport), console errors collected, and
// typing into a field the way a user does.
//
// WEB_DIST=dir tests another build; CHROMIUM=/path another browser;
// screenshots go to target/web-test/ (WEB_TEST_OUT to change).

import { after, before } from 'node:test';
import assert from 'node:assert/strict';
import { mkdirSync, mkdtempSync, rmSync, existsSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { dirname, join, resolve } from 'node:path';
import { fileURLToPath } from 'node:url';
import { chromium } from 'playwright-core';
import { startServer } from './serve.mjs';

const here = dirname(fileURLToPath(import.meta.url));
export const root = resolve(here, '..', '..');
export const dist = resolve(process.env.WEB_DIST || join(root, 'web', 'dist'));
export const out = resolve(process.env.WEB_TEST_OUT || join(root, 'target', 'web-test'));
mkdirSync(out, { recursive: true });

const ARGS = ['--headless', '--no-sandbox', '--disable-gpu', '--no-first-run', '--disable-background-networking'];

/** Registers the server and browser lifetimes with node:test (call once at
 * the top of a test file); returns { open, errors }: `open(width, height,
 * phone)` resolves to a page of the ready app, `errors` lists console
 * errors and warnings of every page. */
export function pageHarness(prefix) {
  let server;
  const contexts = [];
  const profiles = [];
  const errors = [];
  before(async () => {
    assert.ok(existsSync(join(dist, 'index.html')), 'web/dist is missing: run scripts/build-web.sh');
    server = await startServer(dist);
  });
  after(async () => {
    for (const c of contexts) await c.close();
    if (server) await server.close();
    for (const p of profiles) rmSync(p, { recursive: true, force: true });
  });
  const open = async (width, height, phone = false) => {
    const profile = mkdtempSync(join(tmpdir(), `snake-web-${prefix}-`));
    profiles.push(profile);
    const context = await chromium.launchPersistentContext(profile, {
      executablePath: process.env.CHROMIUM || '/usr/bin/chromium',
      args: ARGS,
      headless: true,
      viewport: { width, height },
      ...(phone ? { deviceScaleFactor: 2, isMobile: true, hasTouch: true } : {}),
    });
    contexts.push(context);
    const page = context.pages()[0] || (await context.newPage());
    page.on('console', (msg) => {
      if (msg.type() === 'error' || msg.type() === 'warning') errors.push(`console.${msg.type()}: ${msg.text()}`);
    });
    page.on('pageerror', (e) => errors.push(`page error: ${e.message}`));
    await page.goto(server.url);
    await page.waitForFunction(() => window.snakeApp && window.snakeApp.ready, null, { timeout: 20000 });
    return page;
  };
  return { open, errors };
}

/** Enters a value in a number field the way a user does. */
export async function type(page, selector, value) {
  await page.fill(selector, String(value));
  await page.press(selector, 'Enter');
}

/** The screen point (CSS px) of the world point (x, y) m on the view as
 * last drawn. */
export const screenOf = (page, x, y) =>
  page.evaluate(([x, y]) => {
    const a = window.snakeApp;
    const r = document.getElementById('view').getBoundingClientRect();
    return { X: r.left + r.width / 2 + (x - a.view.cx) * a.view.s, Y: r.top + r.height / 2 - (y - a.view.cy) * a.view.s };
  }, [x, y]);
