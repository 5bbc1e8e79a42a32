// Loopback static server for the browser bench: bench/web at /, the wasm build and the run's
// inputs (bench/.work) at /pkg/ and /work/, and the two peer packages under /node_modules/; or
// (startAppServer) the demo page for the drawn-mouth bench.
// Sends COOP/COEP so the page is cross-origin isolated: performance.now() in the Worker then has
// 5 us steps instead of 100 us.
import { createServer } from 'node:http';
import { createReadStream } from 'node:fs';
import { stat } from 'node:fs/promises';
import { extname, join, normalize, resolve, sep } from 'node:path';

const types = {
  '.html': 'text/html; charset=utf-8',
  '.js': 'text/javascript; charset=utf-8',
  '.mjs': 'text/javascript; charset=utf-8',
  '.json': 'application/json; charset=utf-8',
  '.wasm': 'application/wasm',
  '.wav': 'audio/wav',
  '.css': 'text/css; charset=utf-8',
};

export function startServer(repoRoot, pkgDir = 'bench/.work/pkg', mounts = benchMounts(repoRoot, pkgDir)) {
  const server = createServer(async (req, res) => {
    const path = decodeURIComponent(new URL(req.url ?? '/', 'http://loopback').pathname);
    const mount = mounts.find((m) => path.startsWith(m.prefix));
    let file = mount && normalize(join(mount.dir, path.slice(mount.prefix.length)));
    if (!file || !(file === mount.dir || file.startsWith(mount.dir + sep))) {
      res.writeHead(403).end();
      return;
    }
    let info = await stat(file).catch(() => null);
    if (info?.isDirectory()) {
      file = join(file, 'index.html');
      info = await stat(file).catch(() => null);
    }
    if (!info?.isFile()) {
      res.writeHead(404).end(`not found: ${path}`);
      return;
    }
    res.writeHead(200, {
      'Content-Type': types[extname(file)] ?? 'application/octet-stream',
      'Content-Length': info.size,
      'Cache-Control': 'no-store',
      'Cross-Origin-Opener-Policy': 'same-origin',
      'Cross-Origin-Embedder-Policy': 'require-corp',
    });
    createReadStream(file).pipe(res);
  });
  return new Promise((resolve) => {
    server.listen(0, '127.0.0.1', () => {
      resolve({ url: `http://127.0.0.1:${server.address().port}`, close: () => server.close() });
    });
  });
}

/** The bench page: bench/web, the run's files and the two peers. */
function benchMounts(repoRoot, pkgDir) {
  return [
    // bench/web's modules import the wasm glue as ../.work/pkg/, which resolves to /.work/pkg/.
    { prefix: '/.work/pkg/', dir: join(repoRoot, pkgDir) },
    { prefix: '/work/', dir: join(repoRoot, 'bench/.work') },
    { prefix: '/node_modules/wlipsync/', dir: join(repoRoot, 'node_modules/wlipsync') },
    { prefix: '/node_modules/@met4citizen/headaudio/', dir: join(repoRoot, 'node_modules/@met4citizen/headaudio') },
    { prefix: '/', dir: join(repoRoot, 'bench/web') },
  ];
}

/** The demo page itself (`webDir`, default web/), with the bench's wasm build and `modelDir` as
 * /models/, and bench/web and the run's files at /bench/ and /work/ for the bench's own code. */
export function startAppServer(repoRoot, pkgDir, modelDir, webDir = join(repoRoot, 'web')) {
  return startServer(repoRoot, pkgDir, [
    { prefix: '/pkg/', dir: resolve(repoRoot, pkgDir) },
    { prefix: '/models/', dir: modelDir },
    { prefix: '/bench/', dir: join(repoRoot, 'bench/web') },
    { prefix: '/work/', dir: join(repoRoot, 'bench/.work') },
    { prefix: '/', dir: webDir },
  ]);
}
