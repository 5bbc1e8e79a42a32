// Prints the plain closing line CI reads, "N passed, N failed" (", N skipped" when any), and
// writes it to test-results/summary.txt so scripts can repeat it last.
import { mkdirSync, writeFileSync } from 'node:fs';
import { dirname, join } from 'node:path';
import { fileURLToPath } from 'node:url';

const OUTPUT_DIR = join(dirname(fileURLToPath(import.meta.url)), '..', 'test-results');

export default class SummaryReporter {
  constructor() {
    this.results = new Map();
  }

  onTestEnd(test) {
    // Keyed by test so retries count once, with the final outcome.
    this.results.set(test.id, test.outcome());
  }

  onEnd(result) {
    let passed = 0;
    let failed = 0;
    let skipped = 0;
    for (const outcome of this.results.values()) {
      if (outcome === 'expected' || outcome === 'flaky') passed++;
      else if (outcome === 'skipped') skipped++;
      else failed++;
    }
    // A run that broke before or between tests (setup error, timeout) is a failure too.
    if (failed === 0 && result.status !== 'passed') failed = 1;
    const line = `${passed} passed, ${failed} failed${skipped ? `, ${skipped} skipped` : ''}`;
    mkdirSync(OUTPUT_DIR, { recursive: true });
    writeFileSync(join(OUTPUT_DIR, 'summary.txt'), `${line}\n`);
    process.stdout.write(`${line}\n`);
  }

  printsToStdio() {
    return true;
  }
}
