// The static server: right MIME types, the models/ mount, no escape from the served folders.
import { expect, test } from '@playwright/test';

test('wasm is served as application/wasm and JS as JavaScript', async ({ request }) => {
  const wasm = await request.get('/pkg/lipsync_hmm_bg.wasm');
  expect(wasm.status()).toBe(200);
  expect(wasm.headers()['content-type']).toBe('application/wasm');
  const bytes = await wasm.body();
  expect([...bytes.subarray(0, 4)]).toEqual([0x00, 0x61, 0x73, 0x6d]);
  const worklet = await request.get('/worklet/processor.js');
  expect(worklet.headers()['content-type']).toMatch(/^text\/javascript/);
});

test('models/ is mounted and missing files are 404', async ({ request }) => {
  const missing = await request.get('/models/no-such-model.lsm');
  expect(missing.status()).toBe(404);
  const page = await request.get('/no-such-page.html');
  expect(page.status()).toBe(404);
});

test('paths cannot climb out of the served folders', async ({ request }) => {
  for (const path of ['/%2e%2e/Cargo.toml', '/models/%2e%2e/Cargo.toml', '/..%2fCargo.toml']) {
    const response = await request.get(path);
    expect([403, 404], path).toContain(response.status());
    expect(await response.text()).not.toContain('[package]');
  }
});
