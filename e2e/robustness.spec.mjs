// Failures the page recovers from without a reload: a worklet whose engine panics, a device
// rate the engine does not take, WAV files the Rust decoder declines, a synthesis worker that
// dies, files opened in quick succession or cancelled, a face that cannot be drawn. Each also
// checks that errors are reported once, not flooded. `?test-hooks` enables the engines' failure
// hooks (docs/robustness.md).
import { expect, test } from '@playwright/test';
import { execFileSync } from 'node:child_process';
import { join } from 'node:path';
import { ARTIFACTS, pearson, SPEECH_WAV } from './support/audio.mjs';
import { parseCsv } from './support/cli.mjs';
import { watchConsole } from './support/live.mjs';

const ALAW_WAV = join(ARTIFACTS, 'speech-alaw.wav');
const FLOAT64_WAV = join(ARTIFACTS, 'speech-f64.wav');
/** 18 times the test speech (3 minutes, seconds to synthesise): long enough to cancel or overtake. */
const LONG_WAV = join(ARTIFACTS, 'speech-long.wav');

test.beforeAll(() => {
  execFileSync('sox', [SPEECH_WAV, '-e', 'a-law', '-b', '8', ALAW_WAV]);
  execFileSync('sox', [SPEECH_WAV, '-e', 'floating-point', '-b', '64', FLOAT64_WAV]);
  execFileSync('sox', [...Array(18).fill(SPEECH_WAV), LONG_WAV]);
});

async function openPage(page, query = '') {
  await page.goto(`/${query}`);
  await expect(page.locator('#status')).toHaveText(/Ready/, { timeout: 20_000 });
}

const liveFaceCount = (page) => page.evaluate(() => window.lipsync.liveFaces.length);

function lipHeights(csv) {
  const { header, rows } = parseCsv(csv);
  const column = header.indexOf('lip_height');
  return rows.map((r) => r[column]);
}

test('a worklet whose engine panics is replaced, says so once, and faces flow again', async ({ page }) => {
  test.setTimeout(90_000);
  const problems = watchConsole(page);
  await openPage(page, '?test-hooks');
  await page.getByRole('button', { name: 'Start microphone' }).click();
  await expect(page.locator('#status')).toHaveText(/Listening/);
  await expect.poll(() => liveFaceCount(page), { timeout: 15_000 }).toBeGreaterThan(25);

  for (let failure = 1; failure <= 2; failure++) {
    await page.evaluate(() => window.lipsync.panicWorklet());
    await expect.poll(() => page.evaluate(() => window.lipsync.restarts.length), { timeout: 10_000 }).toBe(failure);
    const restart = await page.evaluate(() => window.lipsync.restarts.at(-1));
    console.log(`restart ${failure}: ${restart}`);
    // The Rust message (from the panic hook), not just "unreachable".
    // With a model the engine meters the levels too: its call is the one that panics.
    expect(restart).toMatch(/Rust panic: panicked at src\/wasm\/engine\.rs:\d+:\d+:\s+LiveSynth\.process: panic requested by the test hook/);
    await expect(page.locator('#status')).toHaveText(/The audio engine failed and was restarted/);
    const after = await liveFaceCount(page);
    await expect.poll(() => liveFaceCount(page), { timeout: 10_000 }).toBeGreaterThan(after + 25);
    // The new engine starts its stream over: its decisions count from 0 again, in order (the
    // provisional faces between them carry the index of the face being built).
    const decisions = await page.evaluate(() =>
      window.lipsync.liveFaces.filter((f) => f.final).map((f) => f.index));
    const since = decisions.slice(decisions.lastIndexOf(0));
    expect(since.length, `decisions ${decisions.slice(-30)}`).toBeGreaterThanOrEqual(5);
    expect(since.every((index, i) => index === i), `decisions since the restart ${since}`).toBe(true);
  }
  const levelsBefore = await page.evaluate(() => window.lipsync.levels().length);
  await expect.poll(() => page.evaluate(() => window.lipsync.levels().length), { timeout: 5_000 }).toBeGreaterThan(levelsBefore);
  expect(await page.evaluate(() => window.lipsync.errors)).toEqual([]);
  // At most the panic hook's own console line per failure: no flood.
  expect(problems.length).toBeLessThanOrEqual(2);
});

test('dropped input is shown in the stats line', async ({ page }) => {
  await openPage(page, '?test-hooks');
  await page.getByRole('button', { name: 'Start microphone' }).click();
  await expect(page.locator('#latency')).toHaveText(/ms per 40 ms frame/, { timeout: 10_000 });
  await expect(page.locator('#latency')).not.toHaveText(/Dropped/);
  await page.evaluate(() => window.lipsync.overflowWorklet());
  await expect(page.locator('#latency')).toHaveText(/Dropped: 1 \(input clamped or faces lost\)/, { timeout: 5_000 });
});

test('a 384 kHz device: the rate is named, the audio resampled, the model kept', async ({ page }) => {
  test.setTimeout(60_000);
  const problems = watchConsole(page);
  // The device rate is what an AudioContext gets when the page asks for none.
  await page.addInitScript(() => {
    const Native = window.AudioContext;
    window.NativeAudioContext = Native;
    window.AudioContext = class extends Native {
      constructor(options = {}) {
        super({ ...options, sampleRate: options.sampleRate ?? 384000 });
      }
    };
  });
  await openPage(page);
  const direct = await page.evaluate(async () => {
    const { createLipSync, loadModel } = await import('/lipsync.js');
    const context = new window.NativeAudioContext({ sampleRate: 384000 });
    try {
      await createLipSync(context, { model: await loadModel('/models/default.lsm') });
      return { resolved: true };
    } catch (err) {
      return { name: err.name, message: err.message, sampleRate: err.sampleRate };
    } finally {
      await context.close();
    }
  });
  console.log(`createLipSync at 384 kHz: ${direct.name}: ${direct.message}`);
  expect(direct).toEqual({
    name: 'SampleRateError',
    message: 'the audio runs at 384000 Hz, outside the 8000-192000 Hz the engine takes',
    sampleRate: 384000,
  });

  await page.getByRole('button', { name: 'Start microphone' }).click();
  await expect(page.locator('#status')).toHaveText(
    /Listening to the microphone at 48000 Hz\..*The audio device runs at 384000 Hz, outside the 8000-192000 Hz the engine takes: its audio is resampled to 48000 Hz\./,
  );
  await expect(page.locator('#model-status')).toHaveText('');
  expect(await page.evaluate(() => window.lipsync.modelError)).toBeNull();
  await expect.poll(() => liveFaceCount(page), { timeout: 15_000 }).toBeGreaterThan(25);
  await expect(page.locator('#file-input')).toBeEnabled();
  expect(await page.evaluate(() => window.lipsync.errors)).toEqual([]);
  expect(problems).toEqual([]);
});

// Chromium decodes A-law but not 64-bit float WAVs; the Rust decoder the reverse.
for (const [label, path, decoder] of [['an A-law', ALAW_WAV, 'browser'], ['a 64-bit float', FLOAT64_WAV, 'rust-wav']]) {
  test(`${label} WAV is synthesised in file mode (decoder: ${decoder})`, async ({ page }) => {
    test.setTimeout(90_000);
    const problems = watchConsole(page);
    await openPage(page);
    await page.locator('#file-input').setInputFiles(SPEECH_WAV);
    await expect(page.locator('#status')).toHaveText(/Playing speech\.wav/, { timeout: 30_000 });
    const pcm = await page.evaluate(() => window.lipsync.file);
    const name = path.split('/').at(-1);
    await page.locator('#file-input').setInputFiles(path);
    await expect(page.locator('#status')).toHaveText(new RegExp(`Playing ${name.replace('.', '\\.')}`), { timeout: 30_000 });
    const other = await page.evaluate(() => window.lipsync.file);
    console.log(`${name}: decoder ${other.decoder}, Rust said: ${other.wavError}; ${other.faces} faces`);
    expect(other.decoder).toBe(decoder);
    if (decoder === 'browser') expect(other.wavError).toBeTruthy();
    else expect(other.wavError).toBeNull();
    expect(Math.abs(other.faces - pcm.faces)).toBeLessThanOrEqual(1);
    const [a, b] = [lipHeights(pcm.csv), lipHeights(other.csv)];
    const n = Math.min(a.length, b.length);
    const r = pearson(a.slice(0, n), b.slice(0, n));
    console.log(`${name} vs the 16-bit PCM file: lip height r = ${r.toFixed(3)}`);
    expect(r).toBeGreaterThan(0.9);
    expect(await page.evaluate(() => window.lipsync.errors)).toEqual([]);
    expect(problems).toEqual([]);
  });
}

test('the file-mode status says which decoder ran', async ({ page }) => {
  test.setTimeout(60_000);
  await openPage(page);
  await page.locator('#file-input').setInputFiles(ALAW_WAV);
  // The status moves on to "Playing" quickly; the summary is kept in the debug state.
  await expect(page.locator('#status')).toHaveText(/Playing speech-alaw\.wav/, { timeout: 30_000 });
  await page.getByRole('button', { name: 'Pause' }).click();
  await page.getByLabel('Algorithm').selectOption('paper');
  await expect(page.locator('#status')).toHaveText(/Synthesised speech-alaw\.wav: \d+ faces .*Decoded by the browser: the Rust WAV decoder declined it \(.+\)\./, { timeout: 30_000 });
  await page.locator('#file-input').setInputFiles(SPEECH_WAV);
  await expect(page.locator('#status')).toHaveText(/Playing speech\.wav/, { timeout: 30_000 });
  await page.getByRole('button', { name: 'Pause' }).click();
  await page.getByLabel('Algorithm').selectOption('exact');
  await expect(page.locator('#status')).toHaveText(/Synthesised speech\.wav: .*Decoded by the Rust WAV decoder\./, { timeout: 30_000 });
});

test('a synthesis worker that dies rejects its job, and the next file works', async ({ page }) => {
  test.setTimeout(90_000);
  await openPage(page, '?test-hooks');
  await page.evaluate(() => window.lipsync.crashWorker());
  await page.locator('#file-input').setInputFiles(SPEECH_WAV);
  await expect(page.locator('#status')).toHaveText(/Could not open speech\.wav: the synthesis worker failed: .*test hook/, { timeout: 30_000 });
  await expect(page.locator('#status')).toHaveAttribute('data-kind', 'error');
  // Another file: choosing the same one again fires no change event.
  await page.locator('#file-input').setInputFiles(FLOAT64_WAV);
  await expect(page.locator('#status')).toHaveText(/Playing speech-f64\.wav/, { timeout: 30_000 });
  const info = await page.evaluate(() => window.lipsync.file);
  expect(info.decoder).toBe('rust-wav');
  expect(info.faces).toBeGreaterThan(200);
  expect((await page.evaluate(() => window.lipsync.errors)).length).toBe(1);
});

test('two files in quick succession: the second file\'s track is shown', async ({ page }) => {
  test.setTimeout(90_000);
  await openPage(page);
  await page.locator('#file-input').setInputFiles(LONG_WAV);
  await expect(page.locator('#status')).toHaveText(/Synthesising speech-long\.wav/, { timeout: 30_000 });
  await page.locator('#file-input').setInputFiles(SPEECH_WAV);
  await expect(page.locator('#status')).toHaveText(/Playing speech\.wav/, { timeout: 30_000 });
  // Long enough for the first file's synthesis to have finished had it not been cancelled.
  await page.waitForTimeout(4_000);
  const info = await page.evaluate(() => window.lipsync.file);
  expect(info.name).toBe('speech.wav');
  expect(Math.abs(info.faces - info.duration / 0.04)).toBeLessThanOrEqual(1);
  await expect(page.locator('#status')).not.toHaveText(/speech-long/);
  expect(await page.evaluate(() => window.lipsync.errors)).toEqual([]);
});

test('a long synthesis can be cancelled and the next file works', async ({ page }) => {
  test.setTimeout(90_000);
  await openPage(page);
  await page.locator('#file-input').setInputFiles(LONG_WAV);
  await expect(page.locator('#status')).toHaveText(/Synthesising speech-long\.wav/, { timeout: 30_000 });
  await page.getByRole('button', { name: 'Cancel synthesis' }).click();
  await expect(page.locator('#status')).toHaveText('Cancelled speech-long.wav.');
  await expect(page.getByRole('button', { name: 'Cancel synthesis' })).toBeDisabled();
  expect(await page.evaluate(() => window.lipsync.file)).toBeNull();
  await page.locator('#file-input').setInputFiles(SPEECH_WAV);
  await expect(page.locator('#status')).toHaveText(/Playing speech\.wav/, { timeout: 30_000 });
  expect(await page.evaluate(() => window.lipsync.errors)).toEqual([]);
});

test('a face that cannot be drawn is reported once and the last good face stays', async ({ page }) => {
  await openPage(page);
  const good = Array.from({ length: 54 }, (_, i) => (i % 2 ? 0.5 : -0.3) + i * 0.001);
  await page.evaluate((shape) => window.lipsync.setShape(shape), good);
  await expect.poll(() => page.evaluate(() => window.lipsync.shownShape()[0])).toBeCloseTo(good[0], 5);
  const framesBefore = await page.evaluate(() => window.lipsync.frames);
  await page.evaluate(() => window.lipsync.setShape(new Array(54).fill(Number.NaN)));
  await page.waitForTimeout(1_500);
  const state = await page.evaluate(() => ({
    errors: window.lipsync.errors, shown: window.lipsync.shownShape(), frames: window.lipsync.frames,
  }));
  console.log(`drawing errors in 1.5 s: ${JSON.stringify(state.errors)}; frames drawn ${state.frames - framesBefore}`);
  expect(state.errors).toEqual(['Drawing failed: coordinate 0 of the face is NaN; showing the last good face.']);
  state.shown.forEach((v, i) => expect(v).toBeCloseTo(good[i], 5));
  expect(state.frames - framesBefore).toBeGreaterThan(20);
  await page.evaluate((shape) => window.lipsync.setShape(shape.map((v) => v * 0.9)), good);
  await expect.poll(() => page.evaluate(() => window.lipsync.shownShape()[0])).toBeCloseTo(good[0] * 0.9, 5);
  expect((await page.evaluate(() => window.lipsync.errors)).length).toBe(1);
});

test('a browser-decoded file longer than 4 hours is refused with its length', async ({ page }) => {
  await openPage(page);
  const message = await page.evaluate(async () => {
    const { mixToMono } = await import('/lipsync.js');
    // A stand-in AudioBuffer: 5 h at 48 kHz would need 3.5 GB to decode for real.
    const buffer = { length: 5 * 3600 * 48000, sampleRate: 48000, numberOfChannels: 1, getChannelData: () => { throw new Error('read'); } };
    try {
      mixToMono(buffer);
      return null;
    } catch (err) {
      return err.message;
    }
  });
  expect(message).toBe('too long: 5.0 h of audio exceeds the limit of 4 h');
});
