// Shared steps of the live-microphone tests: open the page, start the microphone with the
// drawn frames recorded, and collect what the page saw.
import { expect } from '@playwright/test';

/** Collects the page's console errors and uncaught errors. */
export function watchConsole(page) {
  const problems = [];
  page.on('console', (msg) => {
    if (msg.type() === 'error') problems.push(msg.text());
  });
  page.on('pageerror', (err) => problems.push(String(err)));
  return problems;
}

/** Opens the page (with URL `query`), records every drawn frame, starts the microphone. */
export async function startMicrophone(page, query = '') {
  await page.goto(`/${query}`);
  await expect(page.locator('#status')).toHaveText(/Ready/, { timeout: 20_000 });
  await page.evaluate(() => window.lipsync.recordDrawn());
  await page.getByRole('button', { name: 'Start microphone' }).click();
  await expect(page.locator('#status')).toHaveText(/Listening/);
}

/** Waits until the worklet has consumed `seconds` of the stream; returns what the page saw. */
export async function record(page, seconds) {
  await expect
    .poll(() => page.evaluate(() => window.lipsync.liveFaces.at(-1)?.streamTime ?? 0), { timeout: 30_000 })
    .toBeGreaterThan(seconds);
  return page.evaluate(() => ({
    drawn: window.lipsync.takeDrawn(),
    faces: window.lipsync.liveFaces.slice(),
    levels: window.lipsync.levels(),
    closed: window.lipsync.closedLipHeight(),
    errors: window.lipsync.errors,
    sampleRate: window.lipsync.sampleRate,
    texts: window.lipsync.calibrationTexts,
  }));
}
