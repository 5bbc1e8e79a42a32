// The microphone as a new user meets it: the drawn mouth opens during the first word, in the
// calibrated and the adaptive mode, and keeps working when a new AudioContext runs at another
// sample rate (e2e/live-silence.spec.mjs: a microphone delivering digital silence).
import { expect, test } from '@playwright/test';
import { FIRST_WORD, FIRST_WORD_WAV, firstWordEnd } from './support/audio.mjs';
import { launchWith } from './support/browser.mjs';
import { record, startMicrophone, watchConsole } from './support/live.mjs';

/** How much wider than closed the drawn inner lips must be to count as open (eye-corner units;
 * the model's open vowels reach 0.15-0.3). */
const OPEN_BY = 0.05;
/** A level (dBFS) above which the first word has begun. */
const ONSET_DB = -40;

/** Stream time (s) of the first 10 ms level above ONSET_DB. */
function soundOnset(levels) {
  const k = levels.findIndex((rms) => rms > 0 && 20 * Math.log10(rms) > ONSET_DB);
  return k < 0 ? null : k / 100;
}

/** The drawn mouth while the first word is heard: onset, the widest drawn, and when. */
function firstWord(run) {
  const onset = soundOnset(run.levels);
  expect(onset, 'the fake microphone delivered no sound').not.toBeNull();
  // Chromium starts the fake microphone's file when capture starts: the word must come near
  // 0.3 s of the stream, or this run would not test a cold start.
  expect(onset).toBeGreaterThan(FIRST_WORD.onset - 0.1);
  expect(onset).toBeLessThan(FIRST_WORD.onset + 0.25);
  const end = onset + (firstWordEnd() - FIRST_WORD.onset);
  const during = run.drawn.filter((d) => d.streamTime >= onset && d.streamTime <= end);
  const before = run.drawn.filter((d) => d.streamTime < onset - 0.05);
  const widest = during.reduce((best, d) => (d.lipHeight > best.lipHeight ? d : best), { lipHeight: -Infinity });
  return { onset, end, during, before, widest };
}

function expectOpensDuringFirstWord(run, label) {
  const { onset, end, during, before, widest } = firstWord(run);
  const opensAt = during.find((d) => d.lipHeight >= run.closed + OPEN_BY);
  console.log(
    `${label}: word ${onset.toFixed(2)}-${end.toFixed(2)} s of the stream, ${during.length} frames drawn in it; ` +
      `closed ${run.closed.toFixed(3)}, widest drawn ${widest.lipHeight.toFixed(3)} at ${widest.streamTime?.toFixed(3)} s; ` +
      `open from ${opensAt ? `${((opensAt.streamTime - onset) * 1000).toFixed(0)} ms after the onset` : 'never'}`,
  );
  expect(during.length).toBeGreaterThan(5);
  expect(opensAt, `${label}: the drawn mouth stayed shut through "${FIRST_WORD.word}"`).toBeTruthy();
  // Shut before the word (a few frames of the cold start's first faces may precede it).
  for (const d of before) expect(d.lipHeight).toBeLessThan(run.closed + 0.02);
  expect(run.errors).toEqual([]);
  return opensAt;
}

// Chromium takes its fake microphone's file at launch: this file's tests get their own browser.
test.use({ launchOptions: launchWith(FIRST_WORD_WAV) });

test.describe('a speech file whose first word begins 0.3 s in', () => {
  test('calibrated mode: the drawn mouth opens during the first word while calibrating', async ({ page }) => {
    const problems = watchConsole(page);
    await startMicrophone(page);
    const run = await record(page, firstWordEnd() + 0.5);
    const opensAt = expectOpensDuringFirstWord(run, 'calibrated');
    // The calibration refines while the face moves: the face that opened it was still calibrating.
    const face = run.faces.findLast((f) => f.streamTime <= opensAt.streamTime);
    expect(face.calibration).toBeLessThan(1);
    expect(run.texts.some((t) => /Calibrating/.test(t))).toBe(true);
    expect(problems).toEqual([]);
  });

  test('adaptive mode (?calibrate=0): the drawn mouth opens during the first word', async ({ page }) => {
    const problems = watchConsole(page);
    await startMicrophone(page, '?calibrate=0');
    await expect(page.locator('#calibration-result')).toHaveText('Adapting continuously.');
    const run = await record(page, firstWordEnd() + 0.5);
    expectOpensDuringFirstWord(run, 'adaptive');
    // Adaptive means from the first face: nothing waits for a calibration.
    expect(run.faces.every((f) => f.calibration === 1)).toBe(true);
    expect(run.texts.some((t) => /Calibrating/.test(t))).toBe(false);
    expect(problems).toEqual([]);
  });

  test('waiting calibration (?calibrate-wait=1.5): the mouth stays closed through the first word, then follows', async ({ page }) => {
    const problems = watchConsole(page);
    await startMicrophone(page, '?calibrate-wait=1.5');
    // An engine without the waiting calibration refuses the switch with a message, not silently.
    await expect.poll(() => page.evaluate(() => window.lipsync.liveFaces.length + window.lipsync.errors.length), { timeout: 10_000 }).toBeGreaterThan(0);
    expect(await page.evaluate(() => window.lipsync.errors), 'the engine must take waitForCalibration').toEqual([]);
    const run = await record(page, 4);
    const { onset, end, during } = firstWord(run);
    // The paper's calibration: one closed shape, `source` silence, until the period is over.
    const waiting = run.faces.filter((f) => f.streamTime < 1.4);
    const held = waiting[0].lipHeight;
    const widestDuring = Math.max(...during.map((d) => d.lipHeight));
    const after = run.drawn.filter((d) => d.streamTime > 1.6);
    const widestAfter = Math.max(...after.map((d) => d.lipHeight));
    console.log(`waiting: word ${onset.toFixed(2)}-${end.toFixed(2)} s, held lip height ${held.toFixed(4)} (the model's closed mouth ${run.closed.toFixed(4)}), widest drawn in the word ${widestDuring.toFixed(4)}, after the calibration ${widestAfter.toFixed(3)}`);
    expect(waiting.length).toBeGreaterThan(100);
    expect(waiting.every((f) => f.source === 'silence' && f.lipHeight === held)).toBe(true);
    expect(held).toBeLessThan(run.closed + 0.05);
    expect(widestDuring).toBeLessThan(held + 1e-3);
    // Then the face follows the speech.
    expect(widestAfter).toBeGreaterThan(held + OPEN_BY);
    expect(run.texts.some((t) => /the mouth stays closed until it is done/.test(t))).toBe(true);
    expect(run.texts).toContain('Calibrated.');
    expect(run.errors).toEqual([]);
    expect(problems).toEqual([]);
  });

  test('a new AudioContext at another sample rate between sessions keeps working', async ({ page }) => {
    test.setTimeout(90_000);
    const problems = watchConsole(page);
    const session = async (label) => {
      const run = await record(page, 6);
      // 25 decisions per second of audio, none missing, and a mouth that opens on the speech.
      const finals = run.faces.filter((f) => f.final !== false);
      const gaps = finals.slice(1).filter((f, k) => f.index !== finals[k].index + 1);
      const seconds = finals.at(-1).streamTime - finals[0].streamTime;
      const widest = Math.max(...run.drawn.map((d) => d.lipHeight));
      console.log(`${label} at ${run.sampleRate} Hz: ${((finals.length - 1) / seconds).toFixed(2)} decisions/s, widest drawn ${widest.toFixed(3)} (closed ${run.closed.toFixed(3)})`);
      expect(gaps).toEqual([]);
      expect(Math.abs((finals.length - 1) / seconds - 25)).toBeLessThan(1);
      expect(widest).toBeGreaterThan(run.closed + OPEN_BY);
      // Closed where the microphone is quiet: frames with 150 ms of levels below -50 dBFS around them.
      const quiet = run.drawn.filter((d) => {
        const k = Math.round(d.streamTime * 100);
        const around = run.levels.slice(Math.max(0, k - 15), k + 1);
        return around.length === 16 && around.every((rms) => rms === 0 || 20 * Math.log10(rms) < -50);
      });
      const widestQuiet = Math.max(...quiet.map((d) => d.lipHeight));
      console.log(`${label}: ${quiet.length} drawn frames in quiet stretches, widest ${widestQuiet.toFixed(3)}`);
      expect(quiet.length).toBeGreaterThan(10);
      expect(widestQuiet).toBeLessThan(run.closed + 0.03);
      expect(run.errors).toEqual([]);
      return run;
    };
    await startMicrophone(page);
    const first = await session('first session');
    await page.getByRole('button', { name: 'Stop microphone' }).click();
    const rate = first.sampleRate === 22050 ? 16000 : 22050;
    await page.evaluate((sampleRate) => window.lipsync.restartAudio({ sampleRate }), rate);
    await page.evaluate(() => window.lipsync.recordDrawn());
    await page.getByRole('button', { name: 'Start microphone' }).click();
    await expect(page.locator('#status')).toHaveText(new RegExp(`Listening to the microphone at ${rate} Hz`));
    const second = await session('second session');
    expect(second.sampleRate).toBe(rate);
    expect(problems).toEqual([]);
  });
});

test('the live track draws each face at the centre of its 40 ms, interpolates, extrapolates a bounded time', async ({ page }) => {
  await page.goto('/');
  const got = await page.evaluate(async () => {
    const { LiveTrack, StreamClock } = await import('/live-track.js');
    // A shape whose lip height (y66 - y62, entries 37 and 29) is `v`.
    const face = (index, v) => ({ index, shape: Float32Array.from({ length: 54 }, (_, i) => (i === 37 ? v : 0)) });
    const lip = (s) => (s ? s[37] - s[29] : null);
    const track = new LiveTrack({ horizon: 0.02 });
    const out = { empty: lip(track.shapeAt(0)) };
    track.push(face(0, 0));
    track.push(face(1, 1));
    out.at = [0, 0.02, 0.04, 0.06, 0.07, 0.2].map((t) => lip(track.shapeAt(t)));
    track.push(face(2, 3));
    track.push(face(2, 2)); // a refined estimate of the same face replaces the first
    out.refined = lip(track.shapeAt(0.1));
    const clock = new StreamClock();
    clock.observe(1.0, 1000);
    clock.observe(1.05, 1060); // delivered 10 ms late: the earlier message gives the mapping
    out.clock = clock.at(1100);
    return out;
  });
  expect(got.empty).toBeNull();
  const expected = [0, 0, 0.5, 1, 1.25, 1.5];
  got.at.forEach((v, i) => expect(v).toBeCloseTo(expected[i], 5));
  expect(got.refined).toBeCloseTo(2, 5);
  expect(got.clock).toBeCloseTo(1.1, 9);
});

test('a URL parameter the page cannot use is named, and the defaults are used', async ({ page }) => {
  await page.goto('/?ahead=fast&calibrate=-1');
  await expect(page.locator('#status')).toHaveText(/URL parameter calibrate=-1 ignored: expected 0 \(adapt continuously\) or a number of seconds from 0\.1 to 30; URL parameter ahead=fast ignored: expected a number from 0 to 0\.1\./, { timeout: 20_000 });
  await expect(page.locator('#status')).toHaveAttribute('data-kind', 'error');
  await page.getByRole('button', { name: 'Start microphone' }).click();
  // The default calibration (3 s) is in use.
  await expect(page.locator('#status')).toHaveText(/Listening.*about 3 s to calibrate/);
});

test('calibration parameters the engine cannot take are named, and the default calibration is used', async ({ page }) => {
  const cases = [
    ['?calibrate=0.05', 'URL parameter calibrate=0.05 ignored: expected 0 (adapt continuously) or a number of seconds from 0.1 to 30'],
    ['?calibrate-wait=0', 'URL parameter calibrate-wait=0 ignored: expected a number of seconds from 0.1 to 30'],
    ['?calibrate-wait=soon', 'URL parameter calibrate-wait=soon ignored: expected a number of seconds from 0.1 to 30'],
    ['?calibrate=2&calibrate-wait=2', 'URL parameters calibrate and calibrate-wait ignored: give one of them'],
  ];
  for (const [query, message] of cases) {
    await page.goto(`/${query}`);
    await expect(page.locator('#status'), query).toContainText(message, { timeout: 20_000 });
    await expect(page.locator('#status')).toHaveAttribute('data-kind', 'error');
  }
  await page.getByRole('button', { name: 'Start microphone' }).click();
  await expect(page.locator('#status')).toHaveText(/Listening.*about 3 s to calibrate/);
  await expect(page.locator('#calibration-result')).toHaveText(/the face already follows you/);
});

test('createLipSync and reset() refuse calibration options the engine cannot take, with the reason', async ({ page }) => {
  await page.goto('/');
  await expect(page.locator('#status')).toHaveText(/Ready/, { timeout: 20_000 });
  const got = await page.evaluate(async () => {
    const { createLipSync } = await import('/lipsync.js');
    const context = new AudioContext();
    const attempt = (options) => createLipSync(context, { model: null, ...options }).then(() => 'resolved', (err) => `${err.name}: ${err.message}`);
    const out = {
      negative: await attempt({ calibrateSeconds: -1 }),
      tiny: await attempt({ calibrateSeconds: 0.05 }),
      nan: await attempt({ calibrateSeconds: NaN }),
      long: await attempt({ calibrateSeconds: 601 }),
      waitWithoutCalibration: await attempt({ waitForCalibration: true }),
      waitNotBoolean: await attempt({ calibrateSeconds: 3, waitForCalibration: 'yes' }),
    };
    const node = await createLipSync(context, { model: null });
    try {
      node.reset({ calibrateSeconds: 0.01 });
      out.reset = 'accepted';
    } catch (err) {
      out.reset = `${err.name}: ${err.message}`;
    }
    out.epochAfterRefusedReset = node.epoch;
    await context.close();
    return out;
  });
  const range = 'calibrateSeconds must be 0 (adapt continuously) or 0.1 to 600 seconds';
  expect(got.negative).toBe(`RangeError: createLipSync: ${range}, not -1`);
  expect(got.tiny).toBe(`RangeError: createLipSync: ${range}, not 0.05`);
  expect(got.nan).toBe(`RangeError: createLipSync: ${range}, not NaN`);
  expect(got.long).toBe(`RangeError: createLipSync: ${range}, not 601`);
  expect(got.waitWithoutCalibration).toBe('RangeError: createLipSync: waitForCalibration needs calibrateSeconds > 0 (with 0 the means adapt and there is nothing to wait for)');
  expect(got.waitNotBoolean).toBe('TypeError: createLipSync: waitForCalibration must be true or false, not "yes"');
  expect(got.reset).toBe(`RangeError: reset: ${range}, not 0.01`);
  // A refused reset changes nothing: the stream goes on.
  expect(got.epochAfterRefusedReset).toBe(0);
});
