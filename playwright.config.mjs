// Playwright runs the e2e/ tests in Debian's Chromium (no browser download), with a fake
// microphone that plays the speech WAV made by e2e/global-setup.mjs.
import { execFileSync } from 'node:child_process';
import { defineConfig } from '@playwright/test';
import { SPEECH_WAV } from './e2e/support/audio.mjs';
import { launchWith } from './e2e/support/browser.mjs';

// One free loopback port for the whole run. The config is loaded again in every worker, which
// inherits the runner's environment, so the port is chosen once and passed down.
if (!process.env.LIPSYNC_E2E_PORT) {
  const probe =
    "const s=require('net').createServer();s.listen(0,'127.0.0.1',()=>{console.log(s.address().port);s.close()})";
  process.env.LIPSYNC_E2E_PORT = execFileSync(process.execPath, ['-e', probe]).toString().trim();
}
const port = Number(process.env.LIPSYNC_E2E_PORT);
const baseURL = `http://127.0.0.1:${port}`;

export default defineConfig({
  testDir: 'e2e',
  testMatch: '**/*.spec.mjs',
  globalSetup: './e2e/global-setup.mjs',
  outputDir: 'test-results/playwright',
  timeout: 60_000,
  fullyParallel: false,
  // Two cores: tests that play audio in real time must not compete for them.
  workers: 1,
  retries: 0,
  reporter: [['list'], ['./e2e/summary-reporter.mjs']],
  webServer: {
    command: `node tools/serve.mjs --port ${port}`,
    url: `${baseURL}/`,
    reuseExistingServer: false,
    stdout: 'ignore',
    stderr: 'pipe',
    timeout: 15_000,
  },
  use: {
    baseURL,
    browserName: 'chromium',
    headless: true,
    launchOptions: launchWith(SPEECH_WAV),
  },
});
