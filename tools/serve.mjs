#!/usr/bin/env node
// Zero-dependency static server for the demo: web/ at /, models/ at /models/ (or, with --root,
// one folder at /, e.g. an app with the npm package installed).
// Binds to loopback only. Serves .wasm as application/wasm so the page can compile it streaming.
// Sends COOP/COEP, so the page is cross-origin isolated and the AudioWorklet hands faces over
// through shared memory; --no-isolation leaves them out (the worklet then posts messages, as on
// a host without these headers).
//
// Usage: node tools/serve.mjs [--port 8080] [--host 127.0.0.1] [--root DIR] [--no-isolation]

import { createServer } from 'node:http';
import { createReadStream } from 'node:fs';
import { stat } from 'node:fs/promises';
import { dirname, extname, join, normalize, resolve, sep } from 'node:path';
import { fileURLToPath } from 'node:url';

const repoRoot = resolve(dirname(fileURLToPath(import.meta.url)), '..');

/** URL prefix -> folder; the longest matching prefix wins. */
let mounts = [
  { prefix: '/models/', dir: join(repoRoot, 'models') },
  { prefix: '/', dir: join(repoRoot, 'web') },
];

const mimeTypes = {
  '.html': 'text/html; charset=utf-8',
  '.js': 'text/javascript; charset=utf-8',
  '.mjs': 'text/javascript; charset=utf-8',
  '.css': 'text/css; charset=utf-8',
  '.json': 'application/json; charset=utf-8',
  '.wasm': 'application/wasm',
  '.svg': 'image/svg+xml',
  '.png': 'image/png',
  '.ico': 'image/x-icon',
  '.wav': 'audio/wav',
  '.mp3': 'audio/mpeg',
  '.ogg': 'audio/ogg',
  '.flac': 'audio/flac',
  '.csv': 'text/csv; charset=utf-8',
  '.txt': 'text/plain; charset=utf-8',
  '.lsm': 'application/octet-stream',
};

function parseArgs(argv) {
  const opts = { port: 8080, host: '127.0.0.1', isolation: true };
  for (let i = 0; i < argv.length; i++) {
    const arg = argv[i];
    const value = argv[i + 1];
    if (arg === '--port' && value !== undefined) {
      opts.port = Number(value);
      i++;
    } else if (arg === '--host' && value !== undefined) {
      opts.host = value;
      i++;
    } else if (arg === '--root' && value !== undefined) {
      opts.root = resolve(value);
      i++;
    } else if (arg === '--no-isolation') {
      opts.isolation = false;
    } else {
      throw new Error(`unknown argument '${arg}' (expected --port N, --host ADDR, --root DIR or --no-isolation)`);
    }
  }
  if (!Number.isInteger(opts.port) || opts.port < 0 || opts.port > 65535) {
    throw new Error(`--port must be an integer 0-65535, got '${opts.port}'`);
  }
  if (!['127.0.0.1', '::1', 'localhost'].includes(opts.host)) {
    throw new Error(`--host must be a loopback address (127.0.0.1, ::1, localhost), got '${opts.host}'`);
  }
  return opts;
}

/** Maps a request path to a file inside one mount, or null if it would escape it. */
function resolvePath(urlPath) {
  let decoded;
  try {
    decoded = decodeURIComponent(urlPath);
  } catch {
    return null;
  }
  if (decoded.includes('\0')) return null;
  const mount = mounts.find((m) => decoded.startsWith(m.prefix) || decoded === m.prefix.slice(0, -1));
  if (!mount) return null;
  const rel = decoded.slice(mount.prefix.length);
  const file = normalize(join(mount.dir, rel));
  if (file !== mount.dir && !file.startsWith(mount.dir + sep)) return null;
  return file;
}

function send(res, status, message) {
  res.writeHead(status, { 'Content-Type': 'text/plain; charset=utf-8', 'Cache-Control': 'no-store' });
  res.end(`${status} ${message}\n`);
}

/** Headers that make the page cross-origin isolated (SharedArrayBuffer with its worklet). */
const ISOLATION_HEADERS = {
  'Cross-Origin-Opener-Policy': 'same-origin',
  'Cross-Origin-Embedder-Policy': 'require-corp',
};
let isolationHeaders = ISOLATION_HEADERS;

async function handle(req, res) {
  if (req.method !== 'GET' && req.method !== 'HEAD') {
    res.setHeader('Allow', 'GET, HEAD');
    return send(res, 405, 'method not allowed');
  }
  const url = new URL(req.url ?? '/', 'http://loopback');
  let file = resolvePath(url.pathname);
  if (!file) return send(res, 403, 'forbidden');
  let info = await stat(file).catch(() => null);
  if (info?.isDirectory()) {
    if (!url.pathname.endsWith('/')) {
      res.writeHead(301, { Location: `${url.pathname}/${url.search}` });
      return res.end();
    }
    file = join(file, 'index.html');
    info = await stat(file).catch(() => null);
  }
  if (!info?.isFile()) return send(res, 404, 'not found');
  res.writeHead(200, {
    'Content-Type': mimeTypes[extname(file).toLowerCase()] ?? 'application/octet-stream',
    'Content-Length': info.size,
    // Development server: always serve the latest build.
    'Cache-Control': 'no-store',
    'X-Content-Type-Options': 'nosniff',
    ...isolationHeaders,
  });
  if (req.method === 'HEAD') return res.end();
  createReadStream(file)
    .on('error', () => res.destroy())
    .pipe(res);
}

function main() {
  let opts;
  try {
    opts = parseArgs(process.argv.slice(2));
    if (opts.root) mounts = [{ prefix: '/', dir: opts.root }];
    if (!opts.isolation) isolationHeaders = {};
  } catch (err) {
    console.error(`serve: ${err.message}`);
    process.exit(2);
  }
  const server = createServer((req, res) => {
    handle(req, res).catch((err) => {
      console.error(`serve: ${req.url}: ${err.message}`);
      if (!res.headersSent) send(res, 500, 'internal error');
      else res.destroy();
    });
  });
  server.on('error', (err) => {
    if (err.code === 'EADDRINUSE') {
      console.error(`serve: port ${opts.port} on ${opts.host} is in use; stop the other server or set PORT=...`);
    } else {
      console.error(`serve: ${err.message}`);
    }
    process.exit(1);
  });
  server.listen(opts.port, opts.host, () => {
    const { port } = server.address();
    const host = opts.host.includes(':') ? `[${opts.host}]` : opts.host;
    const served = opts.root ?? 'web/ and models/';
    const isolation = opts.isolation ? 'cross-origin isolated' : 'not cross-origin isolated';
    console.log(`lipsync-hmm demo: http://${host}:${port}/  (serving ${served}, ${isolation}; Ctrl+C stops)`);
  });
  const stop = () => {
    server.close(() => process.exit(0));
    server.closeAllConnections();
  };
  process.on('SIGINT', stop);
  process.on('SIGTERM', stop);
}

main();
