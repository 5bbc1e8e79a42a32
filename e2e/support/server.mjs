// A second demo server for tests that need other headers than the configured one (which is
// cross-origin isolated): tools/serve.mjs on a free loopback port with extra arguments.
import { spawn } from 'node:child_process';
import { join } from 'node:path';
import { REPO_ROOT } from './cli.mjs';

/** Starts tools/serve.mjs with `args`; resolves with {url, close} once it listens. */
export function startDemoServer(args = []) {
  const child = spawn(process.execPath, [join(REPO_ROOT, 'tools/serve.mjs'), '--port', '0', ...args], {
    stdio: ['ignore', 'pipe', 'pipe'],
  });
  let output = '';
  return new Promise((resolve, reject) => {
    child.stdout.on('data', (chunk) => {
      output += chunk;
      const listening = /http:\/\/127\.0\.0\.1:\d+/.exec(output);
      if (listening) resolve({ url: listening[0], close: () => child.kill('SIGTERM') });
    });
    child.stderr.on('data', (chunk) => { output += chunk; });
    child.on('exit', (code) => reject(new Error(`tools/serve.mjs ${args.join(' ')} exited with ${code}: ${output}`)));
  });
}
