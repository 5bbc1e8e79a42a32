// The lip-sync app: model loading, live lip sync from the (fake) microphone, file mode against
// the command line, exports, errors that leave the page working, and the screenshot (npm run screenshot copies it to the docs).
import { expect, test } from '@playwright/test';
import { execFileSync } from 'node:child_process';
import { readFileSync } from 'node:fs';
import { join } from 'node:path';
import { ARTIFACTS, SPEECH_WAV } from './support/audio.mjs';
import { REPO_ROOT, cliSynth, maxCsvDifference, parseCsv } from './support/cli.mjs';
import { mouthPixels } from './support/mouth.mjs';
import { watchConsole } from './support/live.mjs';
import { AUDIO_THREAD, processesWith, threadCpuNs, threadsBelow } from './support/threads.mjs';

async function openPage(page) {
  await page.goto('/');
  await expect(page.locator('#status')).toHaveText(/Ready/, { timeout: 20_000 });
}

async function openWav(page) {
  await page.locator('#file-input').setInputFiles(SPEECH_WAV);
  await expect(page.locator('#status')).toHaveText(/Playing speech\.wav/, { timeout: 30_000 });
}

/** The mouth on the canvas now: interior and opening (interior + teeth) as fractions of the
 * mouth region, and the lip height of the shape drawn. */
async function mouthSignature(page) {
  const { interior, teeth, area, lipHeight } = await mouthPixels(page);
  return { interior: interior / area, opening: (interior + teeth) / area, lipHeight };
}

function pearson(xs, ys) {
  const mean = (v) => v.reduce((a, b) => a + b, 0) / v.length;
  const mx = mean(xs);
  const my = mean(ys);
  let sxy = 0;
  let sxx = 0;
  let syy = 0;
  for (let i = 0; i < xs.length; i++) {
    sxy += (xs[i] - mx) * (ys[i] - my);
    sxx += (xs[i] - mx) ** 2;
    syy += (ys[i] - my) ** 2;
  }
  return sxy / Math.sqrt(sxx * syy);
}

test('the page and the model load without console errors', async ({ page }) => {
  const problems = watchConsole(page);
  await openPage(page);
  await expect(page.locator('#file-input')).toBeEnabled();
  await expect(page.locator('#model-status')).toHaveText('');
  expect(await page.evaluate(() => window.lipsync.modelError)).toBeNull();
  expect(problems).toEqual([]);
});

test('microphone: calibration, 25 decisions per second and faces between, closed mouth in silence, open in speech', async ({ page }) => {
  test.setTimeout(90_000);
  const problems = watchConsole(page);
  await openPage(page);
  await page.getByRole('button', { name: 'Start microphone' }).click();
  await expect(page.locator('#status')).toHaveText(/Listening/);
  await expect(page.locator('#calibration-result')).toHaveText(/Calibrating/);
  await expect(page.locator('#calibration-result')).toHaveText('Calibrated.', { timeout: 20_000 });
  await expect(page.locator('#latency')).toHaveText(/ms per 40 ms frame/, { timeout: 10_000 });

  // One loop of the file (about 10 s), sampling the mouth region meanwhile.
  const audioThreads = threadsBelow(processesWith(SPEECH_WAV), AUDIO_THREAD);
  const cpuBefore = audioThreads.map(threadCpuNs);
  const start = await page.evaluate(() => ({ faces: window.lipsync.liveFaces.length, at: performance.now() }));
  const signatures = [];
  for (let i = 0; i < 40; i++) {
    signatures.push(await mouthSignature(page));
    await page.waitForTimeout(250);
  }
  const cpuAfter = audioThreads.map(threadCpuNs);
  const run = await page.evaluate(() => ({
    faces: window.lipsync.liveFaces,
    levels: window.lipsync.levels(),
    at: performance.now(),
    stats: window.lipsync.stats,
    errors: window.lipsync.errors,
  }));
  // The 40 ms decisions (the 25 fps track); between two, provisional faces on the 10 ms grid.
  const all = run.faces.slice(start.faces);
  const faces = all.filter((f) => f.final !== false);
  const provisional = all.length - faces.length;
  // Faces arrive in render-quantum bursts: the rate is taken between the first and last arrival.
  const seconds = (faces.at(-1).at - faces[0].at) / 1000;
  const rate = (faces.length - 1) / seconds;
  // Face k covers levels 4k..4k+3 (both tracks restart at the same quantum).
  const db = (rms) => (rms > 0 ? 20 * Math.log10(rms) : -120);
  const silent = [];
  const speech = [];
  // Silence: this face and the 3 before it are quiet (the live decoder keeps decoding voice for
  // 2 faces after speech, DEFAULT_HANGOVER_FACES, so those are not silence).
  const faceDb = (index) => {
    const levels = run.levels.slice(4 * index, 4 * index + 4);
    return levels.length < 4 ? null : db(Math.max(...levels));
  };
  for (const f of faces) {
    const level = faceDb(f.index);
    if (level === null) continue;
    const quietBefore = [1, 2, 3].every((k) => f.index - k >= 0 && faceDb(f.index - k) !== null && faceDb(f.index - k) < -55);
    if (level < -55 && quietBefore) silent.push(f.lipHeight);
    else if (level > -30) speech.push(f.lipHeight);
  }
  const mean = (xs) => xs.reduce((a, b) => a + b, 0) / xs.length;
  console.log(
    `mic: ${rate.toFixed(2)} decisions/s and ${provisional} provisional faces over ${seconds.toFixed(1)} s; lip height silence ${mean(silent).toFixed(4)} ` +
      `(${silent.length}) vs speech ${mean(speech).toFixed(4)} (${speech.length}); worklet ${run.stats.sessionMs.toFixed(3)} ms ` +
      `per frame over the session (${run.stats.clock}, of which ${run.stats.postMs.toFixed(3)} ms posting messages)`,
  );
  const gaps = faces.slice(1).map((f, i) => f.index - faces[i].index).filter((d) => d !== 1);
  const audioSeconds = (faces.at(-1).contextTime - faces[0].contextTime);
  console.log(`mic: index gaps ${JSON.stringify(gaps.slice(0, 10))}; audio clock ${audioSeconds.toFixed(2)} s for ${faces.length} faces`);
  expect(gaps).toEqual([]);
  // Three provisional faces (after 10, 20 and 30 ms of the face being built) per decision.
  expect(provisional).toBeGreaterThan(2.9 * faces.length);
  expect(provisional).toBeLessThan(3.1 * faces.length);
  expect(run.errors).toEqual([]);
  expect(problems).toEqual([]);
  // 25 +- 1 per second of the audio clock. The wall clock sees fewer when the render thread
  // starves (this 2-core machine runs other builds): it only has to be close.
  const audioRate = (faces.length - 1) / audioSeconds;
  expect(audioRate).toBeGreaterThan(24);
  expect(audioRate).toBeLessThan(26);
  expect(rate).toBeGreaterThan(22);
  expect(rate).toBeLessThan(26);
  expect(silent.length).toBeGreaterThan(20);
  expect(speech.length).toBeGreaterThan(50);
  expect(mean(silent)).toBeLessThan(0.2 * mean(speech));
  expect(run.stats.dropped).toBe(0);
  // The audio thread's CPU time per 40 ms of audio, from the kernel: Chromium's own graph (about
  // 0.5 ms in headless Chromium, bench/README.md) plus our processor (0.1-0.35 ms). A loose
  // ceiling, a regression guard only: the benchmark has the figures. The page's own figure uses
  // the worklet's Date.now(), which cannot resolve it; it only has to be there.
  expect(audioThreads.length).toBeGreaterThan(0);
  const threadMs = cpuAfter.reduce((sum, ns, i) => sum + (ns - cpuBefore[i]) / 1e6, 0) / (audioSeconds / 0.04);
  console.log(`mic: audio thread CPU ${threadMs.toFixed(3)} ms per 40 ms of audio (${audioThreads.map((t) => t.comm).join(', ')})`);
  expect(threadMs).toBeLessThan(1.25);
  expect(run.stats.clock).toMatch(/now\(\)/);
  expect(run.stats.frames).toBeGreaterThan(100);
  // The mouth on the canvas moved while speaking, and its opening follows the lip height
  // of the live face drawn (the samples land wherever the load lets them, so the test asks
  // for agreement with the drawn face, not for a fixed fraction of the widest opening seen).
  const interiors = signatures.map((s) => s.opening);
  const heights = signatures.map((s) => s.lipHeight);
  const agreement = pearson(interiors, heights);
  console.log(
    `mic canvas: opening ${Math.min(...interiors).toFixed(4)}..${Math.max(...interiors).toFixed(4)}, ` +
      `lip height ${Math.min(...heights).toFixed(3)}..${Math.max(...heights).toFixed(3)}, r = ${agreement.toFixed(3)}`,
  );
  expect(Math.max(...interiors)).toBeGreaterThan(0.005);
  expect(Math.max(...heights)).toBeGreaterThan(3 * Math.max(0.005, Math.min(...heights)));
  expect(agreement).toBeGreaterThan(0.8);
});

test('microphone: skipping calibration switches to adaptive means at once', async ({ page }) => {
  test.setTimeout(60_000);
  await openPage(page);
  await page.getByRole('button', { name: 'Start microphone' }).click();
  await expect(page.getByRole('button', { name: 'Skip calibration' })).toBeEnabled();
  await expect(page.locator('#calibration-result')).toHaveText(/Calibrating/);
  await page.getByRole('button', { name: 'Skip calibration' }).click();
  await expect(page.locator('#calibration-result')).toHaveText('Skipped: adapting continuously.');
  await expect(page.getByRole('button', { name: 'Skip calibration' })).toBeDisabled();
  // The fake microphone's file never pauses for more than 2 s: 4 s of the new stream hold speech.
  await expect
    .poll(() => page.evaluate(() => window.lipsync.liveFaces.at(-1)?.streamTime ?? 0), { timeout: 20_000 })
    .toBeGreaterThan(4);
  // The skip started a new stream: the page's faces and levels are that stream's.
  const run = await page.evaluate(() => ({
    faces: window.lipsync.liveFaces,
    levels: window.lipsync.levels(),
    texts: window.lipsync.calibrationTexts,
    stats: window.lipsync.stats,
    closed: window.lipsync.closedLipHeight(),
  }));
  // Never "Calibrating" again once skipped.
  const skipped = run.texts.indexOf('Skipped: adapting continuously.');
  expect(skipped).toBeGreaterThanOrEqual(0);
  expect(run.texts.slice(skipped)).toEqual(['Skipped: adapting continuously.']);
  await expect(page.locator('#calibration-result')).toHaveText('Skipped: adapting continuously.');
  // The engine runs adaptive means: it reports no calibration pending, from the first face.
  const fresh = run.faces;
  expect(fresh[0].index).toBe(0);
  expect(fresh.length).toBeGreaterThan(80);
  expect(fresh.every((f) => f.calibration === 1)).toBe(true);
  expect(run.stats.calibration).toBe(1);
  // The mouth moves at once: open within 0.5 s of the first speech the new stream heard.
  const speechAt = run.levels.findIndex((rms) => rms > 0.01) / 100;
  const open = fresh.find((f) => f.lipHeight > run.closed + 0.05);
  console.log(`skip: first speech at ${speechAt.toFixed(2)} s of the new stream, first open face at ${open?.streamTime.toFixed(2)} s`);
  expect(speechAt).toBeGreaterThanOrEqual(0);
  expect(open).toBeTruthy();
  expect(open.streamTime - speechAt).toBeLessThan(0.5);
});

test('file mode: a dropped WAV gives the command line track; exports download and parse', async ({ page }) => {
  test.setTimeout(90_000);
  const cliText = cliSynth(SPEECH_WAV);
  const cli = parseCsv(cliText);
  await openPage(page);
  // A real drop event carrying the file.
  const base64 = readFileSync(SPEECH_WAV).toString('base64');
  await page.evaluate((b64) => {
    const bytes = Uint8Array.from(atob(b64), (c) => c.charCodeAt(0));
    const dt = new DataTransfer();
    dt.items.add(new File([bytes], 'speech.wav', { type: 'audio/wav' }));
    document.getElementById('drop-zone').dispatchEvent(new DragEvent('drop', { dataTransfer: dt, bubbles: true, cancelable: true }));
  }, base64);
  await expect(page.locator('#status')).toHaveText(/Playing speech\.wav/, { timeout: 30_000 });
  const info = await page.evaluate(() => window.lipsync.file);
  console.log(`file: ${info.faces} faces of ${info.duration.toFixed(2)} s in ${info.ms.toFixed(0)} ms = ${info.speed.toFixed(0)}x real time (${info.decoder})`);
  expect(info.decoder).toBe('rust-wav');
  const web = parseCsv(info.csv);
  expect(web.rows.length).toBe(cli.rows.length);
  expect(maxCsvDifference(web, cli)).toBeLessThanOrEqual(1e-6);

  const [csvDownload] = await Promise.all([page.waitForEvent('download'), page.getByRole('button', { name: 'Export CSV' }).click()]);
  const csvPath = join(ARTIFACTS, 'export.csv');
  await csvDownload.saveAs(csvPath);
  expect(maxCsvDifference(parseCsv(readFileSync(csvPath, 'utf8')), cli)).toBeLessThanOrEqual(1e-6);
  // Same decoder, same engine, same formatting: the very same bytes.
  expect(readFileSync(csvPath, 'utf8')).toBe(cliText);

  const [jsonDownload] = await Promise.all([page.waitForEvent('download'), page.getByRole('button', { name: 'Export JSON' }).click()]);
  const jsonPath = join(ARTIFACTS, 'export.json');
  await jsonDownload.saveAs(jsonPath);
  const json = JSON.parse(readFileSync(jsonPath, 'utf8'));
  expect(json.faces.length).toBe(cli.rows.length);
  const heightColumn = cli.header.indexOf('lip_height');
  json.faces.forEach((f, i) => {
    expect(f.shape.length).toBe(54);
    expect(Math.abs(f.lipHeight - cli.rows[i][heightColumn])).toBeLessThanOrEqual(1e-6);
  });
});

test('file mode: the real-time algorithm runs on the same file and matches --realtime', async ({ page }) => {
  test.setTimeout(90_000);
  await openPage(page);
  await openWav(page);
  const exact = await page.evaluate(() => window.lipsync.file);
  await page.getByRole('button', { name: 'Pause' }).click();
  await page.getByLabel('Algorithm').selectOption('realtime');
  await expect(page.locator('#status')).toHaveText(/Synthesised speech\.wav/, { timeout: 30_000 });
  const realtime = await page.evaluate(() => window.lipsync.file);
  expect(realtime.mode).toBe('realtime');
  expect(Math.abs(realtime.faces - exact.faces)).toBeLessThanOrEqual(1);
  expect(realtime.csv).not.toBe(exact.csv);
  const cli = parseCsv(cliSynth(SPEECH_WAV, ['--realtime']));
  console.log(`realtime vs CLI --realtime: max difference ${maxCsvDifference(parseCsv(realtime.csv), cli)}`);
  expect(maxCsvDifference(parseCsv(realtime.csv), cli)).toBeLessThanOrEqual(1e-6);
  await page.getByLabel('Algorithm').selectOption('paper');
  await expect(page.locator('#status')).toHaveText(/Synthesised speech\.wav.*faces/, { timeout: 30_000 });
  expect(await page.evaluate(() => window.lipsync.file.mode)).toBe('paper');
});

test('file mode: a FLAC file is decoded by the browser and gives a similar track', async ({ page }) => {
  test.setTimeout(90_000);
  const flac = join(ARTIFACTS, 'speech.flac');
  execFileSync('sox', [SPEECH_WAV, flac]);
  await openPage(page);
  await openWav(page);
  const wav = await page.evaluate(() => window.lipsync.file);
  await page.locator('#file-input').setInputFiles(flac);
  await expect(page.locator('#status')).toHaveText(/Playing speech\.flac/, { timeout: 30_000 });
  const other = await page.evaluate(() => window.lipsync.file);
  expect(other.decoder).toBe('browser');
  const heights = (csv) => parseCsv(csv).rows.map((r) => r[56]);
  const a = heights(wav.csv);
  const b = heights(other.csv);
  expect(Math.abs(a.length - b.length)).toBeLessThanOrEqual(1);
  const n = Math.min(a.length, b.length);
  const mean = (xs) => xs.reduce((s, x) => s + x, 0) / xs.length;
  const ma = mean(a.slice(0, n));
  const mb = mean(b.slice(0, n));
  let sab = 0;
  let saa = 0;
  let sbb = 0;
  for (let i = 0; i < n; i++) {
    sab += (a[i] - ma) * (b[i] - mb);
    saa += (a[i] - ma) ** 2;
    sbb += (b[i] - mb) ** 2;
  }
  const r = sab / Math.sqrt(saa * sbb);
  console.log(`flac (browser decode, resampled to the context rate) vs wav: lip height r = ${r.toFixed(3)}`);
  expect(r).toBeGreaterThan(0.8);
});

test('playback: pause, seek and the face follows the track at the audio clock', async ({ page }) => {
  test.setTimeout(90_000);
  await openPage(page);
  await openWav(page);
  await page.getByRole('button', { name: 'Pause' }).click();
  await expect(page.locator('#status')).toHaveText(/Paused/);
  // Seek to the widest-open frame: the drawn shape is that frame's (between frame centres).
  const target = await page.evaluate(() => {
    const rows = window.lipsync.file.csv.trim().split('\n').slice(1).map((l) => l.split(','));
    return rows.reduce((best, r, i) => (Number(r[56]) > best.h ? { i, h: Number(r[56]) } : best), { i: 0, h: -1 });
  });
  const seconds = target.i * 0.04 + 0.02;
  await page.locator('#seek').fill(String(seconds));
  await expect(page.locator('#position')).toHaveText(`${seconds.toFixed(2)} s`);
  const open = (await mouthSignature(page)).interior;
  await page.locator('#seek').fill('0.3');
  await expect(page.locator('#position')).toHaveText('0.30 s');
  const closed = (await mouthSignature(page)).interior;
  console.log(`mouth interior: open frame ${open.toFixed(4)}, at 0.3 s ${closed.toFixed(4)}`);
  expect(open).toBeGreaterThan(0.01);
  expect(closed).toBeLessThan(open * 0.2);
  // Back to the open frame for the screenshot (`npm run screenshot` copies it to the docs).
  await page.locator('#seek').fill(String(seconds));
  await expect(page.locator('#position')).toHaveText(`${seconds.toFixed(2)} s`);
  await page.waitForTimeout(100);
  await page.screenshot({ path: join(REPO_ROOT, 'test-results', 'screenshot.png'), fullPage: true });
  await page.getByRole('button', { name: 'Play' }).click();
  await expect(page.locator('#status')).toHaveText(/Playing/);
});

test('the eyes blink within 10 s', async ({ page }) => {
  await openPage(page);
  await expect.poll(() => page.evaluate(() => window.lipsync.eyes.blinks), { timeout: 10_000 }).toBeGreaterThan(0);
});

test('a non-audio file shows an error and the page keeps working', async ({ page }) => {
  test.setTimeout(90_000);
  await openPage(page);
  await page.locator('#file-input').setInputFiles({ name: 'notes.txt', mimeType: 'text/plain', buffer: Buffer.from('not audio at all\n'.repeat(50)) });
  await expect(page.locator('#status')).toHaveText(/Could not open notes\.txt/, { timeout: 20_000 });
  await expect(page.locator('#status')).toHaveAttribute('data-kind', 'error');
  await openWav(page);
});

test('a browser without WebAssembly SIMD is told so, not sent to rebuild', async ({ page }) => {
  // The engine is built with simd128; pretend the browser predates it.
  await page.addInitScript(() => {
    const validate = WebAssembly.validate.bind(WebAssembly);
    WebAssembly.validate = (bytes) => (bytes.length < 64 ? false : validate(bytes));
  });
  await page.goto('/');
  await expect(page.locator('#status')).toHaveText(/lacks WebAssembly SIMD .*Chrome 91/, { timeout: 20_000 });
  await expect(page.locator('#status')).toHaveAttribute('data-kind', 'error');
  await expect(page.locator('#status')).not.toHaveText(/npm start/);
});

test('a corrupt model shows an error; the microphone and meter still work', async ({ page }) => {
  const problems = watchConsole(page);
  await page.route('**/models/default.lsm', async (route) => {
    const real = readFileSync(join(REPO_ROOT, 'models', 'default.lsm'));
    const broken = Buffer.from(real);
    for (let i = 64; i < broken.length; i += 97) broken[i] ^= 0x5a;
    await route.fulfill({ status: 200, contentType: 'application/octet-stream', body: broken });
  });
  await page.goto('/');
  await expect(page.locator('#model-status')).toHaveText(/Model error: the model cannot be used: model file is corrupted \(checksum [0-9a-f]{8}, expected [0-9a-f]{8}\)/, { timeout: 20_000 });
  console.log(`corrupt model: ${await page.locator('#model-status').textContent()}`);
  await expect(page.locator('#status')).toHaveText(/Ready \(level meter only\)/);
  await page.getByRole('button', { name: 'Start microphone' }).click();
  await expect(page.locator('#status')).toHaveText(/Listening/);
  await expect.poll(() => page.evaluate(() => window.lipsync.levels().length), { timeout: 10_000 }).toBeGreaterThan(100);
  expect(problems).toEqual([]);
});

// Each bad model file and the message that names its own fault (src/model/format.rs).
const BAD_MODELS = {
  'not a model': [() => Buffer.from('hello, not a model'), /not a lipsync-hmm model \(the file does not start with the LSM signature\)/],
  'a newer format version': [
    () => {
      const bytes = Buffer.from(readFileSync(join(REPO_ROOT, 'models', 'default.lsm')));
      bytes.writeUInt16LE(99, 4);
      return bytes;
    },
    /model format version 99 is newer than this build supports \(\d+\); update lipsync-hmm/,
  ],
  truncated: [
    () => readFileSync(join(REPO_ROOT, 'models', 'default.lsm')).subarray(0, 100),
    /model file is truncated: \d+ bytes expected, 100 present/,
  ],
};
for (const [kind, [make, message]] of Object.entries(BAD_MODELS)) {
  test(`a model file that is ${kind} says so`, async ({ page }) => {
    await page.route('**/models/default.lsm', (route) => route.fulfill({ status: 200, body: make() }));
    await page.goto('/');
    await expect(page.locator('#model-status')).toHaveText(new RegExp(`Model error: the model cannot be used: ${message.source}`), { timeout: 20_000 });
    console.log(`${kind}: ${await page.locator('#model-status').textContent()}`);
    await expect(page.getByRole('button', { name: 'Start microphone' })).toBeEnabled();
  });
}

for (const [name, pattern] of [['NotAllowedError', /permission was denied/], ['NotFoundError', /No microphone was found/]]) {
  test(`microphone ${name} gives a clear message and the page keeps working`, async ({ page }) => {
    // The fake media flags always grant a device, so the browser's refusal is simulated.
    await page.addInitScript((errorName) => {
      navigator.mediaDevices.getUserMedia = () => Promise.reject(new DOMException('refused', errorName));
    }, name);
    await openPage(page);
    await page.getByRole('button', { name: 'Start microphone' }).click();
    await expect(page.locator('#status')).toHaveText(pattern);
    await expect(page.getByRole('button', { name: 'Start microphone' })).toBeEnabled();
    await openWav(page);
  });
}
