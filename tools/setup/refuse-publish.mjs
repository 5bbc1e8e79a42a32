#!/usr/bin/env node
// package.json prepublishOnly: `npm publish` stops here unless LIPSYNC_HMM_PUBLISH=1 is set, so
// the package cannot be published by accident (npm pack and installing the tarball still work).
if (process.env.LIPSYNC_HMM_PUBLISH !== '1') {
  console.error('lipsync-hmm: refusing to publish. Set LIPSYNC_HMM_PUBLISH=1 to publish deliberately.');
  process.exit(1);
}
