// Headless Chromium for the e2e tests: Debian's browser (no download) and a fake microphone
// playing one file (Chromium reads it once per launch, so a test wanting another input launches
// its own browser through test.use({ launchOptions: launchWith(file) })).

/** Launch options for Chromium with `fakeMicrophone` (a WAV file) as its microphone. */
export function launchWith(fakeMicrophone) {
  return {
    executablePath: '/usr/bin/chromium',
    args: [
      '--no-sandbox',
      '--disable-gpu',
      '--disable-quic',
      '--no-first-run',
      '--disable-background-networking',
      '--disable-component-update',
      '--disable-sync',
      '--autoplay-policy=no-user-gesture-required',
      '--use-fake-ui-for-media-stream',
      '--use-fake-device-for-media-stream',
      `--use-file-for-fake-audio-capture=${fakeMicrophone}`,
    ],
  };
}
