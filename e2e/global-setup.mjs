// Makes the test speech before the browser starts (the fake microphone reads it at launch).
import { makeFirstWordWav, makeSilenceWav, makeSpeechWav, readWav } from './support/audio.mjs';
import { buildCli, CLI } from './support/cli.mjs';

export default function globalSetup() {
  const path = makeSpeechWav();
  const { rate, samples } = readWav(path);
  const firstWordEnd = makeFirstWordWav();
  makeSilenceWav();
  // LIPSYNC_E2E_NO_CLI_BUILD=1 skips the build when target/release/lipsync is known to be fresh.
  if (!process.env.LIPSYNC_E2E_NO_CLI_BUILD) buildCli();
  console.log(`e2e: release CLI ${CLI}`);
  console.log(`e2e: test speech ${path} (${(samples.length / rate).toFixed(2)} s at ${rate} Hz); first word 0.30-${firstWordEnd.toFixed(2)} s`);
}
