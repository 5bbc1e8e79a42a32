// The live level meter: the 10 ms RMS track computed by Rust inside the AudioWorklet must follow
// the input's own RMS track, and the page must show it.
import { expect, test } from '@playwright/test';
import { writeFileSync } from 'node:fs';
import { join } from 'node:path';
import {
  ARTIFACTS,
  SPEECH_WAV,
  bestAlignment,
  driftAlignment,
  range,
  readWav,
  rmsTrack,
  shiftedTracks,
} from './support/audio.mjs';

const MIN_CORRELATION = 0.95;

function referenceTrack() {
  const { rate, samples } = readWav(SPEECH_WAV);
  return rmsTrack(samples, rate);
}

function referenceShiftedTracks() {
  const { rate, samples } = readWav(SPEECH_WAV);
  return shiftedTracks(samples, rate);
}

async function openPage(page) {
  await page.goto('/');
  await expect(page).toHaveTitle(/lipsync-hmm/);
  await expect(page.locator('#status')).toHaveText(/Ready/, { timeout: 15_000 });
}

async function pageLevels(page) {
  return page.evaluate(() => window.lipsync.levels());
}

test('the page shell has its controls, labelled', async ({ page }) => {
  await openPage(page);
  await expect(page.getByRole('heading', { name: 'lipsync-hmm' })).toBeVisible();
  await expect(page.getByRole('button', { name: 'Start microphone' })).toBeEnabled();
  await expect(page.getByLabel(/Drop an audio file/)).toBeEnabled();
  await expect(page.getByRole('meter', { name: 'Input level' })).toBeVisible();
  await expect(page.getByRole('status')).toBeVisible();
  const box = await page.locator('#stage').boundingBox();
  expect(box.width).toBeGreaterThan(200);
  // The microphone button is reachable from the keyboard.
  await page.keyboard.press('Tab');
  await expect(page.locator('#mic-button')).toBeFocused();
});

test('worklet RMS of the microphone follows the input, and the meter shows it', async ({ page }) => {
  const reference = referenceTrack();
  await openPage(page);
  await page.getByRole('button', { name: 'Start microphone' }).click();
  await expect(page.locator('#status')).toHaveText(/Listening/);
  await expect(page.getByRole('button', { name: 'Stop microphone' })).toHaveAttribute('aria-pressed', 'true');

  // Watch the meter while a whole loop of the fake microphone's file plays.
  const warmup = 50;
  const needed = warmup + reference.length + 20;
  const shown = [];
  const deadline = Date.now() + (needed / 100) * 1000 + 15_000;
  let levels = [];
  while (levels.length < needed) {
    if (Date.now() > deadline) throw new Error(`only ${levels.length} of ${needed} levels arrived`);
    shown.push(Number(await page.getByRole('meter', { name: 'Input level', exact: true }).getAttribute('aria-valuenow')));
    await page.waitForTimeout(50);
    levels = await pageLevels(page);
  }
  const { errors, dropped, sampleRate } = await page.evaluate(() => ({
    errors: window.lipsync.errors,
    dropped: window.lipsync.track.dropped,
    sampleRate: window.lipsync.sampleRate,
  }));
  expect(errors).toEqual([]);
  expect(dropped).toBe(0);

  // One alignment for the whole loop of the file: a global offset plus a constant drift of the
  // capture clock (see driftAlignment), not a shift chosen per window.
  const alignment = driftAlignment(levels, referenceShiftedTracks(), {
    start: warmup,
    length: reference.length,
  });
  console.log(
    `mic @ ${sampleRate} Hz: r = ${alignment.r.toFixed(4)} over ${alignment.frames} frames, ` +
      `gain ${alignment.gain.toFixed(3)}, offset ${alignment.offsetMs} ms, ` +
      `capture drift ${alignment.driftMsPerSecond} ms/s (${alignment.driftMs.toFixed(1)} ms over the loop)`,
  );
  if (alignment.r <= MIN_CORRELATION) {
    writeFileSync(join(ARTIFACTS, 'mic-track.json'), JSON.stringify({ levels, sampleRate, alignment }));
  }
  expect(alignment.r).toBeGreaterThan(MIN_CORRELATION);
  // Echo cancellation, noise suppression and gain control are off: the levels are the file's.
  expect(alignment.gain).toBeGreaterThan(0.8);
  expect(alignment.gain).toBeLessThan(1.25);
  // A capture clock within 1 % of the file's (10 ms per second).
  expect(Math.abs(alignment.driftMsPerSecond)).toBeLessThanOrEqual(10);

  // The meter showed both speech and the silences between sentences.
  expect(Math.max(...shown)).toBeGreaterThan(-30);
  expect(Math.min(...shown)).toBeLessThan(-50);
  await expect(page.locator('#level-readout')).toHaveText(/dBFS/);

  await page.getByRole('button', { name: 'Stop microphone' }).click();
  await expect(page.locator('#status')).toHaveText(/stopped/);
});

test('a dropped file plays through the worklet and its RMS track matches', async ({ page }) => {
  const reference = referenceTrack();
  await openPage(page);
  await page.locator('#file-input').setInputFiles(SPEECH_WAV);
  await expect(page.locator('#status')).toHaveText(/Playing speech\.wav/);
  await expect(page.locator('#status')).toHaveText(/Finished speech\.wav/, {
    timeout: (reference.length / 100) * 1000 + 15_000,
  });
  const levels = await pageLevels(page);
  expect(await page.evaluate(() => window.lipsync.errors)).toEqual([]);
  // The track starts when playback starts, give or take a few render quanta.
  expect(levels.length).toBeGreaterThan(reference.length - 20);
  const length = reference.length - 40;
  const alignment = bestAlignment(levels, reference, {
    start: 20,
    length,
    lags: range(-20, 21),
    circular: false,
  });
  console.log(`file: r = ${alignment.r.toFixed(4)} at lag ${alignment.lag} frames`);
  expect(alignment.r).toBeGreaterThan(MIN_CORRELATION);
});
