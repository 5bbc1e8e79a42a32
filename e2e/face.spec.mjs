// The face renderer (web/face.js) and the page layout around it.
import { expect, test } from '@playwright/test';
import { mouthPixels } from './support/mouth.mjs';

async function openPage(page) {
  await page.goto('/');
  await expect(page.locator('#status')).toHaveText(/Ready/, { timeout: 15_000 });
}

/** Mouth-interior and teeth pixels of the face canvas showing the neutral shape opened by `openBy`. */
async function mouthPixelsOpenedBy(page, openBy) {
  await page.evaluate(async (amount) => {
    const { NEUTRAL_SHAPE, openMouth } = await import('/face-shapes.js');
    window.lipsync.setShape(amount > 0 ? openMouth(NEUTRAL_SHAPE, amount) : NEUTRAL_SHAPE);
    // Two displayed frames: the next one draws the new shape.
    await new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r)));
  }, openBy);
  const { interior, teeth, area } = await mouthPixels(page);
  return { interior, teeth, area };
}

test('an open mouth shows a dark interior and teeth, a closed one does not', async ({ page }) => {
  await openPage(page);
  const closed = await mouthPixelsOpenedBy(page, 0);
  const open = await mouthPixelsOpenedBy(page, 0.25);
  const slightly = await mouthPixelsOpenedBy(page, 0.06);
  console.log(`mouth pixels: closed ${JSON.stringify(closed)}, slightly ${JSON.stringify(slightly)}, open ${JSON.stringify(open)}`);
  expect(open.interior).toBeGreaterThan(open.area * 0.03);
  expect(open.teeth).toBeGreaterThan(open.area * 0.005);
  // Closed lips: at most the dark lip seam, no teeth.
  expect(closed.interior).toBeLessThan(open.interior * 0.05);
  expect(closed.teeth).toBeLessThan(open.teeth * 0.05);
  // Opening is gradual: a small opening shows less interior than a wide one.
  expect(slightly.interior).toBeGreaterThan(closed.interior);
  expect(slightly.interior).toBeLessThan(open.interior);
});

test('the face is redrawn at display rate and rejects malformed shapes', async ({ page }) => {
  await openPage(page);
  const before = await page.evaluate(() => window.lipsync.frames);
  await page.waitForTimeout(1000);
  const after = await page.evaluate(() => window.lipsync.frames);
  expect(after - before).toBeGreaterThan(20);
  const message = await page.evaluate(async () => {
    const { drawFace } = await import('/face.js');
    try {
      drawFace(document.createElement('canvas').getContext('2d'), new Float32Array(10));
      return 'no error';
    } catch (err) {
      return `${err.name}: ${err.message}`;
    }
  });
  expect(message).toMatch(/RangeError: .*54 numbers/);
});

test('eyes blink every 2-6 s for about 150 ms and make small saccades', async ({ page }) => {
  await openPage(page);
  const stats = await page.evaluate(async () => {
    const { createEyes } = await import('/face.js');
    // A small deterministic generator (mulberry32) so the test is reproducible.
    let seed = 12345;
    const random = () => {
      seed = (seed + 0x6d2b79f5) | 0;
      let t = Math.imul(seed ^ (seed >>> 15), 1 | seed);
      t = (t + Math.imul(t ^ (t >>> 7), 61 | t)) ^ t;
      return ((t ^ (t >>> 14)) >>> 0) / 4294967296;
    };
    const eyes = createEyes({ random, now: 0 });
    const starts = [];
    const durations = [];
    let closedSince = null;
    let maxClosure = 0;
    let maxGaze = 0;
    const targets = new Set();
    for (let t = 0; t <= 120_000; t += 4) {
      eyes.update(t);
      maxClosure = Math.max(maxClosure, eyes.closure);
      maxGaze = Math.max(maxGaze, Math.abs(eyes.gazeX), Math.abs(eyes.gazeY));
      targets.add(eyes.saccadeTo.join(','));
      if (eyes.closure > 0 && closedSince === null) {
        closedSince = t;
        starts.push(t);
      } else if (eyes.closure === 0 && closedSince !== null) {
        durations.push(t - closedSince);
        closedSince = null;
      }
    }
    const intervals = starts.slice(1).map((s, i) => s - starts[i]);
    return { blinks: starts.length, intervals, durations, maxClosure, maxGaze, saccades: targets.size };
  });
  expect(stats.blinks).toBeGreaterThan(120 / 6 - 1);
  expect(stats.blinks).toBeLessThan(120 / 2 + 1);
  for (const interval of stats.intervals) {
    expect(interval).toBeGreaterThanOrEqual(2000);
    expect(interval).toBeLessThanOrEqual(6000 + 160);
  }
  for (const duration of stats.durations) {
    expect(duration).toBeGreaterThanOrEqual(130);
    expect(duration).toBeLessThanOrEqual(170);
  }
  expect(stats.maxClosure).toBeGreaterThan(0.95);
  expect(stats.saccades).toBeGreaterThan(40);
  expect(stats.maxGaze).toBeLessThanOrEqual(0.6);
});

for (const dpr of [1, 2]) {
  test.describe(`at devicePixelRatio ${dpr}`, () => {
    test.use({ deviceScaleFactor: dpr });
    test('the canvas backing store matches its size on screen', async ({ page }) => {
      await openPage(page);
      const check = () =>
        page.evaluate(() => {
          const c = document.getElementById('stage');
          return { width: c.width, height: c.height, cssWidth: c.clientWidth, cssHeight: c.clientHeight, dpr: devicePixelRatio };
        });
      for (const viewport of [{ width: 1100, height: 800 }, { width: 420, height: 800 }]) {
        await page.setViewportSize(viewport);
        await expect.poll(async () => {
          const c = await check();
          return c.width === Math.round(c.cssWidth * c.dpr) && c.height === Math.round(c.cssHeight * c.dpr);
        }).toBe(true);
      }
    });
  });
}

test.describe('on a narrow screen', () => {
  test.use({ viewport: { width: 360, height: 740 } });
  test('nothing overflows sideways and the controls come in order', async ({ page }) => {
    await openPage(page);
    const overflow = await page.evaluate(() => document.documentElement.scrollWidth - window.innerWidth);
    expect(overflow).toBeLessThanOrEqual(0);
    const order = await page.evaluate(() =>
      ['h1', '#mic-button', '#calibration', '#drop-zone', '#stage', '#level-meter', '#status'].map(
        (sel) => document.querySelector(sel).getBoundingClientRect().top,
      ),
    );
    expect([...order].sort((a, b) => a - b)).toEqual(order);
  });
});

test('keyboard only: start the microphone, skip calibration, reach the file controls', async ({ page }) => {
  await openPage(page);
  await page.keyboard.press('Tab');
  await expect(page.getByRole('button', { name: 'Start microphone' })).toBeFocused();
  await page.keyboard.press('Enter');
  await expect(page.locator('#status')).toHaveText(/Listening/);
  await expect(page.getByRole('button', { name: 'Skip calibration' })).toBeEnabled();
  await page.keyboard.press('Tab');
  await expect(page.getByRole('button', { name: 'Skip calibration' })).toBeFocused();
  await page.keyboard.press('Enter');
  await expect(page.locator('#calibration-result')).toHaveText(/Skipped/);
  await page.keyboard.press('Tab');
  await expect(page.getByLabel(/Drop an audio file/)).toBeFocused();
  await page.keyboard.press('Tab');
  await expect(page.getByLabel('Algorithm')).toBeFocused();
  await page.keyboard.press('ArrowDown');
  await expect(page.getByLabel('Algorithm')).toHaveValue('paper');
});
