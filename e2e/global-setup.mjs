// Makes the test speech before the browser starts (the fake microphone reads it at launch).
import { makeSpeechWav, readWav } from './support/audio.mjs';

export default function globalSetup() {
  const path = makeSpeechWav();
  const { rate, samples } = readWav(path);
  console.log(`e2e: test speech ${path} (${(samples.length / rate).toFixed(2)} s at ${rate} Hz)`);
}
