// How the worklet hands faces to the page: through shared memory where the page is cross-origin
// isolated (tools/serve.mjs sends COOP/COEP), in batches of posted messages where it is not (a
// host without these headers, started here with --no-isolation). Both deliver every face and
// level in order, say which path they took, and recover from a failed worklet.
import { expect, test } from '@playwright/test';
import { startDemoServer } from './support/server.mjs';
import { watchConsole } from './support/live.mjs';

let plain;

test.beforeAll(async () => {
  plain = await startDemoServer(['--no-isolation']);
});

test.afterAll(() => plain?.close());

/** Opens the page at `base`, starts the microphone, waits for `seconds` of faces. */
async function listen(page, base, seconds, query = '') {
  await page.goto(`${base}/${query}`);
  await expect(page.locator('#status')).toHaveText(/Ready/, { timeout: 20_000 });
  await page.getByRole('button', { name: 'Start microphone' }).click();
  await expect(page.locator('#status')).toHaveText(/Listening/);
  await expect.poll(() => page.evaluate(() => window.lipsync.liveFaces.at(-1)?.streamTime ?? 0), { timeout: 30_000 })
    .toBeGreaterThan(seconds);
  // A stats message comes once a second.
  await expect(page.locator('#latency')).toHaveText(/ms per 40 ms frame/, { timeout: 5_000 });
  return page.evaluate(() => ({
    isolated: window.crossOriginIsolated,
    transport: window.lipsync.transport,
    faces: window.lipsync.liveFaces.map((f) => ({ index: f.index, final: f.final, streamTime: f.streamTime })),
    levels: window.lipsync.track.count ?? null,
    levelCount: window.lipsync.levels().length,
    stats: window.lipsync.stats,
    line: document.getElementById('latency').textContent,
    errors: window.lipsync.errors,
  }));
}

/** Every decision in order and three provisional faces before each (the 10 ms grid). */
function expectCompleteStream(run, label) {
  const finals = run.faces.filter((f) => f.final);
  expect(finals.length, label).toBeGreaterThan(50);
  expect(finals.every((f, i) => f.index === finals[0].index + i), `${label}: decisions in order without gaps`).toBe(true);
  const span = finals.at(-1).streamTime - finals[0].streamTime;
  const perSecond = (run.faces.length - 1) / (run.faces.at(-1).streamTime - run.faces[0].streamTime);
  console.log(`${label}: ${run.transport}, ${run.faces.length} faces (${perSecond.toFixed(1)}/s), ${finals.length} decisions over ${span.toFixed(2)} s; ${run.line}`);
  expect(Math.abs(perSecond - 100)).toBeLessThan(5);
  const provisional = run.faces.length - finals.length;
  expect(Math.abs(provisional / finals.length - 3)).toBeLessThan(0.2);
  expect(run.stats.dropped).toBe(0);
  expect(run.stats.missed).toBe(0);
  expect(run.errors).toEqual([]);
}

test('a cross-origin isolated page reads the faces from shared memory: no messages per face', async ({ page }) => {
  const problems = watchConsole(page);
  const run = await listen(page, '', 3);
  expect(run.isolated).toBe(true);
  expect(run.transport).toBe('shared');
  expect(run.stats.transport).toBe('shared');
  // Only the statistics (once a second) cross as messages; the face and level counts are 0.
  expect(run.stats.messages).toBe(0);
  expect(run.line).toMatch(/faces through shared memory/);
  expectCompleteStream(run, 'isolated page');
  expect(problems).toEqual([]);
});

test('a page without COOP/COEP gets the faces in batched messages, as completely', async ({ page }) => {
  const problems = watchConsole(page);
  const run = await listen(page, plain.url, 3);
  expect(run.isolated).toBe(false);
  expect(run.transport).toBe('message');
  expect(run.stats.transport).toBe('message');
  // Two faces per message on the 10 ms grid: about 50 a second.
  const seconds = run.stats.batches * 0.04;
  expect(Math.abs(run.stats.messages / seconds - 50)).toBeLessThan(5);
  expect(run.line).toMatch(/faces posted, \d+ messages\/s/);
  expectCompleteStream(run, 'page without isolation');
  expect(problems).toEqual([]);
});

test('without isolation, a failed worklet is replaced and its faces flow again', async ({ page }) => {
  test.setTimeout(60_000);
  const problems = watchConsole(page);
  await listen(page, plain.url, 1, '?test-hooks');
  await page.evaluate(() => window.lipsync.panicWorklet());
  await expect.poll(() => page.evaluate(() => window.lipsync.restarts.length), { timeout: 10_000 }).toBe(1);
  const after = await page.evaluate(() => window.lipsync.liveFaces.length);
  await expect.poll(() => page.evaluate(() => window.lipsync.liveFaces.length), { timeout: 10_000 }).toBeGreaterThan(after + 100);
  expect(await page.evaluate(() => window.lipsync.transport)).toBe('message');
  expect(await page.evaluate(() => window.lipsync.errors)).toEqual([]);
  expect(problems.length).toBeLessThanOrEqual(1);
});

test('the transport option: a bad value and shared memory where there is none are clear errors', async ({ page }) => {
  await page.goto(`${plain.url}/`);
  await expect(page.locator('#status')).toHaveText(/Ready/, { timeout: 20_000 });
  const errors = await page.evaluate(async () => {
    const { createLipSync } = await import('/lipsync.js');
    const context = new AudioContext();
    const attempt = (options) => createLipSync(context, { model: null, ...options }).then(() => 'resolved', (err) => `${err.name}: ${err.message}`);
    const out = { shared: await attempt({ transport: 'shared' }), bogus: await attempt({ transport: 'fast' }) };
    const fallback = await createLipSync(context, { model: null, transport: 'auto' });
    out.auto = fallback.transport;
    fallback.close();
    await context.close();
    return out;
  });
  expect(errors.shared).toBe("TypeError: createLipSync: transport 'shared' needs a cross-origin isolated page (headers Cross-Origin-Opener-Policy: same-origin and Cross-Origin-Embedder-Policy: require-corp); use 'auto' to fall back to messages");
  expect(errors.bogus).toBe("TypeError: createLipSync: transport must be 'auto', 'shared' or 'message', not \"fast\"");
  expect(errors.auto).toBe('message');
});

test('the shared ring: in order, the oldest lost and counted when the page falls behind, torn slots refused', async ({ page }) => {
  await page.goto('/');
  const got = await page.evaluate(async () => {
    const { createFaceRing, FaceRingReader, FaceRingWriter, RING_FACES, RING_LEVELS } = await import('/worklet/face-ring.js');
    const stride = 5;
    const ring = createFaceRing(stride);
    const writer = new FaceRingWriter(ring, stride);
    const reader = new FaceRingReader(ring, stride);
    const record = new Float32Array(stride);
    const write = (n, epoch = 1) => {
      record.fill(n);
      writer.writeFace(record, 0, epoch, n / 100, n / 100 + 0.5, 1);
    };
    const take = () => {
      const faces = [];
      const runs = [];
      reader.drain(
        (r, epoch, contextTime, streamTime) => faces.push({ first: r[0], last: r[stride - 1], epoch, contextTime, streamTime }),
        (epoch, first, levels, count) => runs.push({ epoch, first, values: Array.from(levels.subarray(0, count)) }),
      );
      return { faces, runs };
    };
    const out = {};
    for (let n = 0; n < 10; n++) write(n);
    out.inOrder = take().faces;
    // The page falls 300 faces behind: the newest remain, the rest are counted.
    for (let n = 10; n < 310; n++) write(n);
    const behind = take().faces;
    out.behind = { count: behind.length, first: behind[0].first, last: behind.at(-1).first, missed: reader.missed, capacity: RING_FACES };
    // The writer laps the reader while it copies: slots it has begun to overwrite are refused.
    for (let n = 310; n < 320; n++) write(n);
    const lapped = [];
    reader.drain((r) => {
      lapped.push(r[0]);
      if (lapped.length === 1) for (let n = 320; n < 320 + RING_FACES; n++) write(n);
    }, () => {});
    out.lapped = { values: lapped, missed: reader.missed };
    // Levels come as runs of consecutive numbers of one epoch.
    for (let k = 0; k < 3; k++) writer.writeLevel(0.1 * k, 1, 40 + k);
    for (let k = 0; k < 2; k++) writer.writeLevel(0.5, 2, k);
    out.levels = take().runs;
    out.levelCapacity = RING_LEVELS;
    // A live node on the shared ring stops reading it when closed.
    const { createLipSync } = await import('/lipsync.js');
    const context = new AudioContext();
    const node = await createLipSync(context, { model: null, transport: 'shared' });
    let levelsAfterClose = 0;
    node.close();
    node.onlevels = () => { levelsAfterClose++; };
    await new Promise((resolve) => setTimeout(resolve, 300));
    out.closed = { reading: node.pollTimer !== null || node.frameRequest !== null, levelsAfterClose };
    await context.close();
    return out;
  });
  expect(got.inOrder.map((f) => f.first)).toEqual([0, 1, 2, 3, 4, 5, 6, 7, 8, 9]);
  expect(got.inOrder.every((f) => f.first === f.last && f.epoch === 1)).toBe(true);
  expect(got.inOrder[3].streamTime).toBeCloseTo(0.53, 9);
  // The slot of the next face may be being written: one fewer than the ring's slots is readable.
  const readable = got.behind.capacity - 1;
  expect(got.behind).toEqual({ count: readable, first: 310 - readable, last: 309, missed: 310 - 10 - readable, capacity: got.behind.capacity });
  // The first face was read before the lap; the other nine slots now hold the newer faces.
  expect(got.lapped.values).toEqual([310]);
  expect(got.lapped.missed).toBe(got.behind.missed + 9);
  expect(got.closed).toEqual({ reading: false, levelsAfterClose: 0 });
  expect(got.levels).toEqual([
    { epoch: 1, first: 40, values: [0, expect.closeTo(0.1, 6), expect.closeTo(0.2, 6)] },
    { epoch: 2, first: 0, values: [0.5, 0.5] },
  ]);
});

test('?transport= on the demo page: message where it could share, shared where it cannot is named', async ({ page }) => {
  await page.goto('/?transport=message');
  await expect(page.locator('#status')).toHaveText(/Ready/, { timeout: 20_000 });
  await page.getByRole('button', { name: 'Start microphone' }).click();
  await expect(page.locator('#status')).toHaveText(/Listening/);
  expect(await page.evaluate(() => [window.crossOriginIsolated, window.lipsync.transport])).toEqual([true, 'message']);
  await page.goto(`${plain.url}/?transport=shared`);
  await expect(page.locator('#status')).toContainText('URL parameter transport=shared ignored: this page is not cross-origin isolated', { timeout: 20_000 });
  await page.getByRole('button', { name: 'Start microphone' }).click();
  await expect(page.locator('#status')).toHaveText(/Listening/);
  expect(await page.evaluate(() => window.lipsync.transport)).toBe('message');
});
