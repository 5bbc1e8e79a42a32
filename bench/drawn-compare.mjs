// Our processor's share of the demo page's audio thread for two or more builds of the page, under
// the same load: the drawn-mouth bench's connected-minus-disconnected measurement
// (bench/drawn.mjs, bench/README.md "The drawn mouth") on GRID test clips, the builds taking
// turns round by round so that a change of the machine's load falls on all of them alike.
//
//   node bench/drawn-compare.mjs --corpus DIR [--rounds 3] [--query '?transport=message']
//        --build NAME=WEBDIR[,PKGDIR][,CHROMIUM-SWITCH...] --build ...
//
// WEBDIR is a copy of web/ (the page and its worklet), PKGDIR its wasm build (default
// WEBDIR/pkg); switches go to Chromium (e.g. --js-flags=--no-wasm-dynamic-tiering). Prints each
// run and the median per build; writes nothing. Needs the model, Chromium and sox.
import { copyFileSync, existsSync, mkdirSync } from 'node:fs';
import { loadavg } from 'node:os';
import { dirname, join, resolve } from 'node:path';
import { fileURLToPath } from 'node:url';
import { gridInput, pageRun } from './drawn.mjs';
import { median } from './drawn-analysis.mjs';

const repo = resolve(dirname(fileURLToPath(import.meta.url)), '..');
const work = join(repo, 'bench/.work');

function parseArgs(argv) {
  const o = { corpus: join(repo, 'corpora/grid_s1'), rounds: 3, query: '', builds: [], model: join(repo, 'models/default.lsm') };
  for (let i = 0; i < argv.length; i++) {
    const a = argv[i];
    if (a === '--corpus') o.corpus = resolve(argv[++i]);
    else if (a === '--rounds') o.rounds = Number(argv[++i]);
    else if (a === '--query') o.query = argv[++i];
    else if (a === '--model') o.model = resolve(argv[++i]);
    else if (a === '--build') {
      const [name, spec] = argv[++i].split(/=(.*)/s);
      const [webDir, pkgDir, ...browserArgs] = (spec ?? '').split(',');
      if (!name || !webDir) throw new Error(`--build NAME=WEBDIR[,PKGDIR][,SWITCH...], got ${argv[i]}`);
      const web = resolve(webDir);
      o.builds.push({ name, webDir: web, pkgDir: resolve(pkgDir || join(web, 'pkg')), browserArgs });
    } else throw new Error(`unknown argument ${a} (see the header of bench/drawn-compare.mjs)`);
  }
  if (o.builds.length < 2) throw new Error('give at least two --build');
  for (const b of o.builds) {
    if (!existsSync(join(b.pkgDir, 'lipsync_hmm_bg.wasm'))) throw new Error(`${b.name}: no wasm build in ${b.pkgDir}`);
  }
  return o;
}

async function main() {
  const o = parseArgs(process.argv.slice(2));
  mkdirSync(join(work, 'models'), { recursive: true });
  copyFileSync(o.model, join(work, 'models', 'default.lsm'));
  const grid = gridInput(o.corpus, work, 4, 'test');
  const runs = Object.fromEntries(o.builds.map((b) => [b.name, []]));
  for (let round = 0; round < o.rounds; round++) {
    // Each round in another order.
    const order = o.builds.map((_, k) => o.builds[(k + round) % o.builds.length]);
    for (const b of order) {
      const load = loadavg()[0];
      const r = await pageRun({ repo, work, pkgDir: b.pkgDir, webDir: b.webDir, browserArgs: b.browserArgs, wav: grid.wav, seconds: 4, query: o.query, ab: true, log: console.log });
      const ab = r.processorAB;
      runs[b.name].push(ab);
      console.log(`round ${round + 1} ${b.name}: processor ${ab.processorMsPer40.toFixed(3)} ms per 40 ms (connected ${ab.connectedMsPer40.toFixed(3)}, p99 ${ab.connectedP99Ms.toFixed(3)}; idle ${ab.idleMsPer40.toFixed(3)}, p99 ${ab.idleP99Ms.toFixed(3)}); load ${load.toFixed(1)}; errors ${r.errors?.length ?? 0}`);
    }
  }
  console.log('\nmedians per build (ms per 40 ms):');
  for (const b of o.builds) {
    const m = (key) => median(runs[b.name].map((r) => r[key])).toFixed(3);
    console.log(`  ${b.name}: processor ${m('processorMsPer40')}; whole thread connected ${m('connectedMsPer40')} (p99 ${m('connectedP99Ms')}), idle ${m('idleMsPer40')} (p99 ${m('idleP99Ms')})`);
  }
}

main().catch((err) => {
  console.error(`drawn-compare: ${err.stack ?? err}`);
  process.exit(1);
});
