// A microphone that delivers digital silence: a closed mouth, faces still flowing, no error,
// in the calibrated and the adaptive mode.
import { expect, test } from '@playwright/test';
import { SILENCE_WAV } from './support/audio.mjs';
import { launchWith } from './support/browser.mjs';
import { record, startMicrophone, watchConsole } from './support/live.mjs';

// Chromium takes its fake microphone's file at launch: this file's tests get their own browser.
test.use({ launchOptions: launchWith(SILENCE_WAV) });

test.describe('a microphone that delivers digital silence', () => {
  for (const [mode, query] of [['calibrated', ''], ['adaptive', '?calibrate=0']]) {
    test(`${mode}: the mouth stays closed and nothing fails`, async ({ page }) => {
      const problems = watchConsole(page);
      await startMicrophone(page, query);
      const run = await record(page, 3);
      expect(run.levels.length).toBeGreaterThan(250);
      // Chromium's fake capture turns a file of zeros into +-1 LSB of 16 bits (-96 dBFS).
      expect(Math.max(...run.levels)).toBeLessThan(10 ** (-90 / 20));
      expect(run.faces.length).toBeGreaterThan(60);
      // Closed: every face is the decoder's silence, within 0.02 eye-corner units of the model's
      // closed mouth (the live path's silence face reads 0.022 against the offline 0.005; an open
      // vowel reaches 0.15-0.3).
      const heights = run.faces.map((f) => f.lipHeight);
      console.log(`${mode}: ${run.faces.length} faces, lip height ${Math.min(...heights).toFixed(4)}..${Math.max(...heights).toFixed(4)}, closed ${run.closed.toFixed(4)}`);
      expect(run.faces.filter((f) => f.source !== 'silence')).toEqual([]);
      for (const f of run.faces) expect(f.lipHeight).toBeLessThan(run.closed + 0.02);
      expect(run.drawn.length).toBeGreaterThan(30);
      for (const d of run.drawn) expect(d.lipHeight).toBeLessThan(run.closed + 0.02);
      expect(run.errors).toEqual([]);
      expect(problems).toEqual([]);
      await expect(page.locator('#status')).toHaveText(/Listening/);
    });
  }
});
