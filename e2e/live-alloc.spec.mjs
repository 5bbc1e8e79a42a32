// The live path allocates nothing per render quantum, on either transport: neither the
// processor's own JS (web/worklet/processor.js, web/worklet/face-ring.js) nor the wasm-bindgen
// glue it calls (web/pkg/lipsync_hmm.js; a Rust `Result` or `Option<f64>` return would come
// back as a fresh array or number). The page's processor runs in Node on the same V8
// (e2e/support/processor-node.mjs), V8's sampling heap profiler counting what the garbage
// collector has already freed.
import { expect, test } from '@playwright/test';
import { execFileSync } from 'node:child_process';
import { join } from 'node:path';
import { REPO_ROOT } from './support/cli.mjs';

const QUANTA = 30_000; // 80 s of audio at 48 kHz
/** Bytes per quantum below which nothing is allocated per quantum: the profiler samples every
 * 64 bytes on average, and the once-a-second statistics may allocate a few bytes. */
const PER_QUANTUM_BYTES = 0.5;

for (const transport of ['shared', 'message']) {
  test(`the processor and the engine's glue allocate nothing per quantum (${transport})`, () => {
    test.setTimeout(120_000);
    const out = execFileSync(process.execPath, [join(REPO_ROOT, 'e2e/support/processor-node.mjs'), transport, String(QUANTA)], { encoding: 'utf8' });
    const result = JSON.parse(out.trim().split('\n').at(-1));
    const perQuantum = (file) => (result.byFile[file] ?? 0) / QUANTA;
    console.log(`${transport}: per quantum processor.js ${perQuantum('processor.js').toFixed(3)} B, face-ring.js ${perQuantum('face-ring.js').toFixed(3)} B, wasm-bindgen glue ${perQuantum('lipsync_hmm.js').toFixed(1)} B; ${result.posted} messages`);
    // It ran: 100 faces and levels a second through the ring, or 50 messages a second.
    const seconds = (QUANTA * 128) / 48000;
    if (transport === 'shared') expect(result.posted).toBeLessThan(seconds * 1.5);
    else expect(Math.abs(result.posted / seconds - 51)).toBeLessThan(3);
    expect(perQuantum('processor.js')).toBeLessThan(PER_QUANTUM_BYTES);
    expect(perQuantum('face-ring.js')).toBeLessThan(PER_QUANTUM_BYTES);
    expect(perQuantum('lipsync_hmm.js')).toBeLessThan(PER_QUANTUM_BYTES);
  });
}
