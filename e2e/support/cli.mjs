// The native command line, for comparing the page's face tracks with `lipsync synth`.
import { execFileSync } from 'node:child_process';
import { existsSync, readFileSync, rmSync } from 'node:fs';
import { join, resolve } from 'node:path';
import { ARTIFACTS } from './audio.mjs';

export const REPO_ROOT = resolve(ARTIFACTS, '..', '..');
export const CLI = join(REPO_ROOT, 'target', 'release', 'lipsync');
export const MODEL = join(REPO_ROOT, 'models', 'default.lsm');

/** Builds the release CLI (cargo skips the work when it is up to date). */
export function buildCli() {
  execFileSync('cargo', ['build', '--release', '--bin', 'lipsync'], { cwd: REPO_ROOT, stdio: ['ignore', 'ignore', 'inherit'] });
  if (!existsSync(CLI)) throw new Error(`cargo build did not produce ${CLI}`);
}

/** `lipsync synth wav --model MODEL` with extra args; returns the CSV text. */
export function cliSynth(wav, extra = []) {
  const out = join(ARTIFACTS, `cli-${Date.now()}.csv`);
  execFileSync(CLI, ['synth', wav, '--model', MODEL, '--out', out, ...extra], { stdio: ['ignore', 'ignore', 'pipe'] });
  const text = readFileSync(out, 'utf8');
  rmSync(out);
  return text;
}

/** CSV text to {header, rows: number[][]} (non-numeric cells kept as strings). */
export function parseCsv(text) {
  const lines = text.trim().split(/\r?\n/);
  const header = lines[0].split(',');
  const rows = lines.slice(1).map((line) => line.split(',').map((v) => (v !== '' && Number.isFinite(Number(v)) ? Number(v) : v)));
  return { header, rows };
}

/** Largest absolute difference between two parsed CSVs of the same shape (Infinity if not). */
export function maxCsvDifference(a, b) {
  if (a.header.join() !== b.header.join() || a.rows.length !== b.rows.length) return Infinity;
  let max = 0;
  a.rows.forEach((row, i) => {
    row.forEach((v, j) => {
      const w = b.rows[i][j];
      if (typeof v === 'number' && typeof w === 'number') max = Math.max(max, Math.abs(v - w));
      else if (v !== w) max = Infinity;
    });
  });
  return max;
}
